"""The outputs of a bench: OMPL benchmark logs, the Planner Arena database, summaries, plots.

Into the bench's folder (:func:`.bench.run_bench` claims it), each file written atomically
(temporary file + ``os.replace``):

* ``<scenario>.log``: one OMPL benchmark log per scenario (experiment), "planners" named
  ``<planner>_<objective>``, our metrics as run properties (:data:`RUN_COLUMNS`);
* ``benchmark.db``: the Planner Arena SQLite database built by OMPL's ``readBenchmarkLog``;
* ``summary.md`` / ``summary.csv``: per scenario x planner x objective (:data:`SUMMARY_FIELDS`),
  computed from the database as read back;
* ``time.png``, ``coverage.png``, ``success.png``: matplotlib plots;
* ``jobs.json``: every job's arguments, pid/host and error (if any).
"""

from __future__ import annotations

import contextlib
import csv
import datetime as _dt
import json
import math
import os
import platform
import re
import socket
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from . import ompl_log as benchlog
from ..run.config import parse_config
from ..storage.folders import atomic_file
from .bench_config import BenchConfig, Scenario
from .sweep import JobRecord

__all__ = ["RUN_COLUMNS", "SUMMARY_FIELDS", "TIME_COLUMNS", "STATUS_LABEL", "error_row", "write_logs", "summarize",
           "write_summary", "write_plots", "write_jobs"]

#: Run properties of every log (``"<name> <TYPE>"``; database column = words joined by ``_``).
RUN_COLUMNS: tuple[str, ...] = (
    "time REAL",                    # planning time [s] (roadmap + query, or solve)
    "total time REAL",              # the whole run in its process: setup, IK, planning, evaluation [s]
    "solved BOOLEAN",               # exact solution (path ends at the goal)
    "approximate solution BOOLEAN",
    "status ENUM",                  # OMPL's PlannerStatus labels
    "best cost REAL",               # path cost under the planning objective
    "information cost REAL",        # path cost under the information objective (c2-bar)
    "J mean REAL",
    "J min REAL",
    "particle coverage REAL",       # fraction of particles p^2..p^k touched (within d_max)
    "solution length REAL",         # joint-space length [rad]
    "palm length REAL",             # workspace length of the palm's path [m]
    "solution segments INTEGER",
    "graph states INTEGER",         # milestones
    "graph motions INTEGER",        # edges
    "collision checks INTEGER",     # validity-checker calls through si
    "motion cost calls INTEGER",    # objective motionCost calls (NULL for path_length)
    "seed INTEGER",
    "error TEXT",                   # the job's error (empty = none)
)
#: Database columns that measure time (differ between otherwise identical runs).
TIME_COLUMNS: tuple[str, ...] = ("time", "total_time")
#: Columns of ``summary.csv`` (and ``summary.md``).
SUMMARY_FIELDS: tuple[str, ...] = (
    "scenario", "planner", "objective", "runs", "success_rate", "path_rate", "time_mean",
    "time_median", "cost_mean", "cost_median", "coverage_mean", "J_mean", "errors",
)

#: OMPL's PlannerStatus labels of our statuses.
STATUS_LABEL = {"exact": "Exact solution", "approximate": "Approximate solution", "failed": "Timeout"}


def error_row(record: JobRecord) -> dict[str, Any]:
    text = (record.error or "error").replace(";", ",").replace("\n", " ").replace("\r", " ")
    return {"solved": False, "approximate solution": False, "status": "Crash", "seed": int(record.args["seed"]), "error": text[:500]}


def _cpu_info() -> str:
    model = platform.processor() or "unknown"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}\n{os.cpu_count()} logical CPUs\n{platform.platform()}\nPython {platform.python_version()}\n"


def _common(bench: BenchConfig, scenario: Scenario, planner: str, objective: str) -> dict[str, Any]:
    cfg = parse_config(bench.run_config(scenario, planner, objective, bench.seed))
    spec = cfg.planner
    common: dict[str, Any] = {
        "objective": objective,
        "planner.type": spec.type,
        "planner.time": spec.time,
        "planner.max_milestones": spec.max_milestones,
        "belief.k": cfg.belief.k,
        "belief.std": " ".join(repr(float(v)) for v in cfg.belief.std),
    }
    for k, v in sorted(spec.params.items()):
        common[f"planner.{k}"] = v
    return common



def write_logs(bench: BenchConfig, records: Sequence[JobRecord], out: Path, start: _dt.datetime,
                seconds: float, time_limit: float) -> list[Path]:
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for rec in records:
        a = rec.args
        row = dict(rec.value) if rec.ok and isinstance(rec.value, Mapping) else error_row(rec)
        rows.setdefault((a["scenario"], f"{a['planner']}_{a['objective']}"), []).append(row)
    setup_info = "\n".join(
        [f"bench {bench.name}: objectives {','.join(bench.objectives)}; planners {','.join(bench.planners)}",
         f"runs {bench.runs}, seeds {bench.seed}..{bench.seed + bench.runs - 1}",
         f"time {bench.time}, max_milestones {bench.max_milestones}, overrides {json.dumps(bench.overrides, sort_keys=True)}"]
    )
    logs = []
    for scenario in bench.scenarios:
        planners = []
        for p in bench.planners:
            for o in bench.objectives:
                planners.append(benchlog.PlannerRuns(
                    name=f"{p}_{o}",
                    runs=rows.get((scenario.name, f"{p}_{o}"), []),
                    common=_common(bench, scenario, p, o),
                ))
        exp = benchlog.Experiment(
            name=scenario.name,
            total_time=float(seconds),
            time_limit=float(time_limit),
            seed=int(bench.seed),
            run_count=bench.runs,
            host=re.sub(r"\s+", "_", socket.gethostname()) or "unknown",
            start_time=start,
            setup_info=setup_info + f"\nscenario {scenario.name}: {scenario.source}\n",
            cpu_info=_cpu_info(),
            properties={"scenario source TEXT": scenario.source.replace(" ", "_")},
        )
        path = out / f"{scenario.name}.log"
        benchlog.write_log(path, exp, planners, RUN_COLUMNS)
        logs.append(path)
    return logs


def _mean(xs: Sequence[float]) -> float | None:
    return float(statistics.fmean(xs)) if xs else None


def _median(xs: Sequence[float]) -> float | None:
    return float(statistics.median(xs)) if xs else None


def summarize(db_path: str | os.PathLike[str], bench: BenchConfig) -> list[dict[str, Any]]:
    """Per scenario x planner x objective, from the database: success rate (exact solutions),
    path rate (any path), mean/median planning time (all runs), mean/median cost, mean particle
    coverage and mean J over the runs with a path."""
    runs = benchlog.read_runs(db_path)
    out = []
    for scenario in bench.scenarios:
        for p in bench.planners:
            for o in bench.objectives:
                sel = [r for r in runs if r["experiment"] == scenario.name and r["planner"] == f"{p}_{o}"]
                ok = [r for r in sel if not r.get("error")]
                with_path = [r for r in ok if r.get("best_cost") is not None]
                n = len(sel)
                out.append({
                    "scenario": scenario.name,
                    "planner": p,
                    "objective": o,
                    "runs": n,
                    "success_rate": (sum(1 for r in sel if r["solved"]) / n) if n else None,
                    "path_rate": (len(with_path) / n) if n else None,
                    "time_mean": _mean([r["time"] for r in ok if r["time"] is not None]),
                    "time_median": _median([r["time"] for r in ok if r["time"] is not None]),
                    "cost_mean": _mean([r["best_cost"] for r in with_path]),
                    "cost_median": _median([r["best_cost"] for r in with_path]),
                    "coverage_mean": _mean([r["particle_coverage"] for r in with_path if r["particle_coverage"] is not None]),
                    "J_mean": _mean([r["J_mean"] for r in with_path if r["J_mean"] is not None]),
                    "errors": n - len(ok),
                })
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_summary(rows: Sequence[Mapping[str, Any]], out: Path, bench: BenchConfig) -> tuple[Path, Path]:
    csv_path, md_path = out / "summary.csv", out / "summary.md"
    with atomic_file(csv_path) as f:
        w = csv.DictWriter(f, fieldnames=list(SUMMARY_FIELDS))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in SUMMARY_FIELDS})
    lines = [
        f"# Benchmark {bench.name}",
        "",
        f"{bench.runs} runs (seeds {bench.seed}..{bench.seed + bench.runs - 1}) per scenario x planner x objective. "
        "success = exact solution; time = planning time [s] over all runs; cost (planning objective), "
        "coverage and J over the runs with a path.",
        "",
        "| " + " | ".join(SUMMARY_FIELDS) + " |",
        "|" + "---|" * len(SUMMARY_FIELDS),
    ]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r[k]) for k in SUMMARY_FIELDS) + " |")
    with atomic_file(md_path) as f:
        f.write("\n".join(lines) + "\n")
    return md_path, csv_path


def write_plots(db_path: Path, bench: BenchConfig, rows: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    runs = benchlog.read_runs(db_path)
    names = list(bench.planner_names)
    n_s = len(bench.scenarios)
    paths = []
    for metric, column, ylabel in (("time", "time", "planning time [s]"),
                                   ("coverage", "particle_coverage", "particle coverage")):
        fig, axes = plt.subplots(1, n_s, figsize=(max(4.0, 0.7 * len(names)) * n_s, 4.0), squeeze=False)
        for ax, scenario in zip(axes[0], bench.scenarios):
            data = [[r[column] for r in runs if r["experiment"] == scenario.name and r["planner"] == nm
                     and r[column] is not None] for nm in names]
            ax.boxplot([d if d else [math.nan] for d in data])
            ax.set_xticks(range(1, len(names) + 1), names, rotation=60, ha="right", fontsize=7)
            ax.set_title(scenario.name)
            ax.set_ylabel(ylabel)
        fig.tight_layout()
        paths.append(_save_fig(fig, out / f"{metric}.png"))
        plt.close(fig)
    fig, axes = plt.subplots(1, n_s, figsize=(max(4.0, 0.7 * len(names)) * n_s, 4.0), squeeze=False)
    for ax, scenario in zip(axes[0], bench.scenarios):
        vals = []
        for nm in names:
            r = next((r for r in rows if r["scenario"] == scenario.name and f"{r['planner']}_{r['objective']}" == nm), None)
            vals.append(r["success_rate"] if r and r["success_rate"] is not None else 0.0)
        ax.bar(range(len(names)), vals)
        ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_ylim(0, 1)
        ax.set_title(scenario.name)
        ax.set_ylabel("success rate (exact)")
    fig.tight_layout()
    paths.append(_save_fig(fig, out / "success.png"))
    plt.close(fig)
    return paths


def _save_fig(fig: Any, path: Path) -> Path:
    with atomic_file(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    return path


def write_jobs(records: Sequence[JobRecord], out: Path) -> Path:
    path = out / "jobs.json"
    data = [{
        "index": r.index,
        **{k: r.args[k] for k in ("scenario", "planner", "objective", "run", "seed")},
        "ok": r.ok,
        "error": r.error,
        "traceback": r.traceback,
        "seconds": r.seconds,
        "pid": r.pid,
        "host": r.host,
    } for r in records]
    with atomic_file(path) as f:
        json.dump(data, f, indent=1)
    return path

