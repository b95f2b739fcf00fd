"""The ``bench`` command: objectives x planners x scenarios x seeds, in OMPL's benchmark format.

A bench YAML (``configs/bench.yaml``)::

    name: bench                      # one token; prefix of nothing, shown in the summary
    objectives: [information, nominal, path_length]
    planners: [PRM, PRMstar, RRTstar, BITstar]     # or geometric::<name>
    scenarios:                       # run configs; relative paths: against this file's folder,
      - no_uncertainty.yaml          #   then the current folder
      - {name: x_unc, config: x_uncertainty.yaml}  # optional explicit experiment name
      - {name: tiny, config: {belief: {k: 16}}}    # or an inline run config
    runs: 10                         # seeds per (scenario, planner, objective)
    seed: 1                          # run r (0-based) uses seed + r, the same for every
                                     #   planner/objective (paired: same belief, same goal)
    time: 5.0                        # common override of planner.time [s]       (optional)
    max_milestones: 1000             # common override of planner.max_milestones (optional)
    overrides: {belief: {k: 32}}     # deep-merged into every scenario config   (optional)
    backend: processes               # sequential | processes | dask (--backend wins)
    workers: 1                       # (--workers wins when given)
    address: null                    # Dask scheduler (--address wins)

Every run is a job of :func:`ompl_infograsp.experiments.sweep.run_sweep`, in a fresh process (OMPL's RNG is
process-global and seeded once per process), seeded with its own seed. Outputs (``--out DIR``),
each written atomically (temporary file + ``os.replace``), into a folder that is new, empty or
this bench's own (never anything else: :mod:`ompl_infograsp.storage.folders`):

* ``<scenario>.log``: one OMPL benchmark log per scenario (experiment), "planners" named
  ``<planner>_<objective>``, our metrics as run properties (:data:`RUN_COLUMNS`);
* ``benchmark.db``: the Planner Arena SQLite database built by OMPL's ``readBenchmarkLog``;
* ``summary.md`` / ``summary.csv``: per scenario x planner x objective (:data:`SUMMARY_FIELDS`),
  computed from the database as read back;
* ``time.png``, ``coverage.png``, ``success.png``: matplotlib plots;
* ``jobs.json``: every job's arguments, pid/host and error (if any);
* ``runs.jsonl``: each finished run as it ended (an interrupted bench resumes from it).

Collision checks are counted by wrapping the SpaceInformation's validity checker in the job's
process (a counter around the same callable); they include every check made through ``si``
(planning), not the pre-grasp IK's direct checker calls. Motion-cost calls are the planning
objective's own counter (``InformationGainObjective.motion_cost_calls``); OMPL's C++
``PathLengthOptimizationObjective`` has no counter, so that column is NULL for ``path_length``.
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
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from numbers import Integral, Real
from pathlib import Path
from typing import Any

from . import ompl_log as benchlog
from ..storage import jsonlog
from ..run.config import SECTIONS, apply_overrides, load_yaml, parse_config
from ..errors import ConfigError
from ..planning.objective import OBJECTIVE_NAMES
from ..storage.folders import atomic_file, claim, fingerprint
from ..planning.planner import PLANNER_TYPES
from .sweep import BACKENDS, JobRecord, SweepOptions, run_sweep

__all__ = [
    "RUN_COLUMNS",
    "SUMMARY_FIELDS",
    "TIME_COLUMNS",
    "Scenario",
    "BenchConfig",
    "BenchResult",
    "load_bench",
    "parse_bench",
    "bench_jobs",
    "bench_job",
    "run_bench",
    "summarize",
]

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

_TOKEN_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_BENCH_KEYS = (
    "name", "objectives", "planners", "scenarios", "runs", "seed", "time", "max_milestones",
    "overrides", "backend", "workers", "address",
)
_STATUS_LABEL = {"exact": "Exact solution", "approximate": "Approximate solution", "failed": "Timeout"}


# ----------------------------------------------------------------------------------------------
# The bench config


@dataclass(frozen=True)
class Scenario:
    """One experiment: a run config (raw YAML mapping, already validated) and its name."""

    name: str
    raw: Mapping[str, Any]
    source: str  # the config path, or "inline"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _TOKEN_RE.match(self.name):
            raise ConfigError("scenarios.name", f"must be one token of [A-Za-z0-9_.-], got {self.name!r}")


@dataclass(frozen=True)
class BenchConfig:
    """A validated bench YAML (see the module docstring)."""

    name: str
    objectives: tuple[str, ...]
    planners: tuple[str, ...]  # bare names, e.g. "PRMstar"
    scenarios: tuple[Scenario, ...]
    runs: int = 1
    seed: int = 1
    time: float | None = None
    max_milestones: int | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    backend: str = "processes"
    workers: int = 1
    address: str | None = None

    def __post_init__(self) -> None:
        if not _TOKEN_RE.match(self.name):
            raise ConfigError("name", f"must be one token of [A-Za-z0-9_.-], got {self.name!r}")
        for key in ("objectives", "planners", "scenarios"):
            if not getattr(self, key):
                raise ConfigError(key, "must list at least one entry")
        for o in self.objectives:
            if o not in OBJECTIVE_NAMES:
                raise ConfigError("objectives", f"unknown objective {o!r}; valid: {', '.join(OBJECTIVE_NAMES)}")
        for p in self.planners:
            if p not in PLANNER_TYPES:
                raise ConfigError("planners", f"unknown planner {p!r}; valid: {', '.join(PLANNER_TYPES)}")
        for key in ("objectives", "planners"):
            v = getattr(self, key)
            if len(set(v)) != len(v):
                raise ConfigError(key, f"entries must be unique, got {list(v)}")
        names = [s.name for s in self.scenarios]
        if len(set(names)) != len(names):
            raise ConfigError("scenarios", f"scenario names must be unique, got {names} (give each a name:)")
        if isinstance(self.runs, bool) or not isinstance(self.runs, Integral) or self.runs < 1:
            raise ConfigError("runs", f"must be an integer >= 1, got {self.runs!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, Integral) or self.seed < 0:
            raise ConfigError("seed", f"must be an integer >= 0, got {self.seed!r}")
        if self.time is not None and (
            isinstance(self.time, bool) or not isinstance(self.time, Real) or not math.isfinite(self.time) or self.time <= 0
        ):
            raise ConfigError("time", f"must be a positive number of seconds, got {self.time!r}")
        m = self.max_milestones
        if m is not None and (isinstance(m, bool) or not isinstance(m, Integral) or m < 1):
            raise ConfigError("max_milestones", f"must be a positive integer, got {m!r}")
        if not isinstance(self.overrides, Mapping):
            raise ConfigError("overrides", f"must be a mapping of config sections, got {self.overrides!r}")
        for k in self.overrides:
            if k not in SECTIONS or k in ("seed", "name"):
                raise ConfigError(f"overrides.{k}", f"unknown section; valid: {', '.join(s for s in SECTIONS if s not in ('seed', 'name'))}")
        SweepOptions(backend=self.backend, workers=self.workers, address=self.address)  # validates

    @property
    def planner_names(self) -> tuple[str, ...]:
        """Log "planner" names ``<planner>_<objective>`` (planner-major order)."""
        return tuple(f"{p}_{o}" for p in self.planners for o in self.objectives)

    def run_config(self, scenario: Scenario, planner: str, objective: str, seed: int) -> dict[str, Any]:
        """The raw run config of one job (overrides applied; :func:`parse_config` accepts it)."""
        raw = _deep_merge(dict(scenario.raw), dict(self.overrides))
        raw = apply_overrides(raw, seed=seed, planner=planner, objective=objective, time=self.time)
        if self.max_milestones is not None:
            raw["planner"] = {**(raw.get("planner") or {}), "max_milestones": int(self.max_milestones)}
        raw["output"] = {**(raw.get("output") or {}), "figure": False, "html": False}
        return raw


def _deep_merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def _str_list(raw: Any, key: str) -> tuple[str, ...]:
    if isinstance(raw, str):
        raw = [s.strip() for s in raw.split(",") if s.strip()]
    if not isinstance(raw, (list, tuple)) or not all(isinstance(s, str) and s for s in raw):
        raise ConfigError(key, f"must be a list of names, got {raw!r}")
    return tuple(raw)


def _resolve(path: str, base_dir: Path | None, key: str) -> Path:
    p = Path(path).expanduser()
    candidates = [p] if p.is_absolute() else ([base_dir / p] if base_dir else []) + [Path.cwd() / p]
    for c in candidates:
        if c.is_file():
            return c
    raise ConfigError(key, f"scenario config not found: {path} (looked in {', '.join(str(c.parent) for c in candidates)})")


def _absolute_mesh_file(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """A scenario config whose relative ``scene.object.file`` is made absolute (relative to the
    scenario file's folder), so the job's raw config reads the same mesh from anywhere."""
    obj = (data.get("scene") or {}).get("object") if isinstance(data.get("scene"), Mapping) else None
    f = obj.get("file") if isinstance(obj, Mapping) else None
    if not isinstance(f, str) or f.startswith("package://") or Path(f).is_absolute():
        return data
    return {**data, "scene": {**data["scene"], "object": {**obj, "file": str((folder / f).resolve())}}}


def _scenario(raw: Any, i: int, base_dir: Path | None) -> Scenario:
    key = f"scenarios[{i}]"
    name = None
    if isinstance(raw, Mapping):
        extra = set(raw) - {"name", "config"}
        if extra or "config" not in raw:
            raise ConfigError(key, f"expected a path or {{name:, config: path-or-mapping}}, got keys {sorted(raw)}")
        name, cfg = raw.get("name"), raw["config"]
        if name is not None and not isinstance(name, str):
            raise ConfigError(f"{key}.name", f"must be a string, got {name!r}")
    else:
        cfg = raw
    if isinstance(cfg, str):
        path = _resolve(cfg, base_dir, key)
        try:
            data = load_yaml(path)
        except ConfigError as exc:
            raise ConfigError(f"{key} ({cfg})", exc.problem) from None
        source = str(path)
        default_name = data.get("name") if isinstance(data.get("name"), str) else path.stem
        data = _absolute_mesh_file(data, path.parent)
    elif isinstance(cfg, Mapping):
        data, source, default_name = dict(cfg), "inline", cfg.get("name") or f"scenario{i}"
    else:
        raise ConfigError(key, f"must be a config path or a mapping, got {cfg!r}")
    name = name or str(default_name)
    try:
        parse_config(data)
    except ConfigError as exc:
        raise ConfigError(f"{key} ({source}): {exc.key}", exc.problem) from None
    return Scenario(name=name, raw=data, source=source)


def parse_bench(raw: Any, base_dir: str | os.PathLike[str] | None = None) -> BenchConfig:
    """Validate a loaded bench YAML; ``base_dir`` resolves relative scenario paths first."""
    if not isinstance(raw, Mapping):
        raise ConfigError("bench", f"must be a mapping, got {type(raw).__name__}")
    for k in raw:
        if k not in _BENCH_KEYS:
            raise ConfigError(str(k), f"unknown key; valid: {', '.join(_BENCH_KEYS)}")
    base = Path(base_dir) if base_dir is not None else None
    planners = tuple(p.split("::", 1)[1] if p.startswith("geometric::") else p
                     for p in _str_list(raw.get("planners", ["PRMstar"]), "planners"))
    scen_raw = raw.get("scenarios")
    if not isinstance(scen_raw, (list, tuple)) or not scen_raw:
        raise ConfigError("scenarios", f"must be a non-empty list of config paths, got {scen_raw!r}")
    scenarios = tuple(_scenario(s, i, base) for i, s in enumerate(scen_raw))
    name = raw.get("name", "bench")
    if not isinstance(name, str):
        raise ConfigError("name", f"must be a string, got {name!r}")
    bench = BenchConfig(
        name=name,
        objectives=_str_list(raw.get("objectives", list(OBJECTIVE_NAMES)), "objectives"),
        planners=planners,
        scenarios=scenarios,
        runs=raw.get("runs", 1),
        seed=raw.get("seed", 1),
        time=raw.get("time"),
        max_milestones=raw.get("max_milestones"),
        overrides=raw.get("overrides") or {},
        backend=raw.get("backend", "processes"),
        workers=raw.get("workers", 1),
        address=raw.get("address"),
    )
    for job in bench_jobs(bench):  # every run config must parse, before anything runs
        try:
            parse_config(job["raw"])
        except ConfigError as exc:
            raise ConfigError(f"scenario {job['scenario']} x {job['planner']} x {job['objective']}: {exc.key}",
                              exc.problem) from None
    return bench


def load_bench(path: str | os.PathLike[str]) -> BenchConfig:
    """Read and validate a bench YAML file (scenario paths relative to its folder, then cwd)."""
    p = Path(path)
    return parse_bench(load_yaml(p), base_dir=p.resolve().parent)


def bench_jobs(bench: BenchConfig) -> list[dict[str, Any]]:
    """One job dict (the keyword arguments of :func:`bench_job`) per run, scenario-major."""
    jobs = []
    for scenario in bench.scenarios:
        for planner in bench.planners:
            for objective in bench.objectives:
                for r in range(bench.runs):
                    seed = bench.seed + r
                    jobs.append({
                        "scenario": scenario.name,
                        "planner": planner,
                        "objective": objective,
                        "run": r,
                        "seed": seed,
                        "raw": bench.run_config(scenario, planner, objective, seed),
                    })
    return jobs


# ----------------------------------------------------------------------------------------------
# One run (in its own process)


def bench_job(scenario: str, planner: str, objective: str, run: int, seed: int, raw: Mapping[str, Any]) -> dict[str, Any]:
    """Plan one run of the bench in this process (OMPL seeded here, once) and return its metrics.

    The returned dict maps :data:`RUN_COLUMNS` names (without type) to values.
    """
    from ..run import pipeline
    from ..seeding import quiet_ompl, seed_ompl

    t0 = time.perf_counter()
    cfg = parse_config(dict(raw))
    quiet_ompl()
    seed_ompl(cfg.seed)
    outcome = pipeline.run(cfg)
    plan, ev, terms = outcome.plan, outcome.evaluation, outcome.objective_terms
    checks = outcome.query.collision_checks
    calls = getattr(outcome.objective, "motion_cost_calls", None)
    has_path = plan.status != "failed"
    return {
        "time": float(plan.planning_time),
        "total time": time.perf_counter() - t0,
        "solved": plan.status == "exact",
        "approximate solution": plan.status == "approximate",
        "status": _STATUS_LABEL.get(plan.status, "Unknown status"),
        "best cost": float(plan.cost) if has_path else None,
        "information cost": terms.get("information_cost"),
        "J mean": terms.get("J_mean"),
        "J min": terms.get("J_min"),
        "particle coverage": ev.coverage if ev is not None else None,
        "solution length": ev.joint_length if ev is not None else None,
        "palm length": ev.palm_length if ev is not None else None,
        "solution segments": max(len(plan.path) - 1, 0) if has_path else None,
        "graph states": int(plan.milestones),
        "graph motions": int(plan.edges),
        "collision checks": int(checks),
        "motion cost calls": int(calls) if calls is not None else None,
        "seed": int(seed),
        "error": None,
    }


def _error_row(record: JobRecord) -> dict[str, Any]:
    text = (record.error or "error").replace(";", ",").replace("\n", " ").replace("\r", " ")
    return {"solved": False, "approximate solution": False, "status": "Crash", "seed": int(record.args["seed"]), "error": text[:500]}


# ----------------------------------------------------------------------------------------------
# Outputs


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


@dataclass(frozen=True)
class BenchResult:
    """What :func:`run_bench` wrote: paths, job records and the summary rows."""

    out: Path
    logs: tuple[Path, ...]
    database: Path
    records: tuple[JobRecord, ...]
    summary: tuple[dict[str, Any], ...]
    plots: tuple[Path, ...]
    seconds: float

    @property
    def errors(self) -> int:
        """Number of jobs that raised or whose process died."""
        return sum(1 for r in self.records if not r.ok)


def _write_logs(bench: BenchConfig, records: Sequence[JobRecord], out: Path, start: _dt.datetime,
                seconds: float, time_limit: float) -> list[Path]:
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for rec in records:
        a = rec.args
        row = dict(rec.value) if rec.ok and isinstance(rec.value, Mapping) else _error_row(rec)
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


def _write_summary(rows: Sequence[Mapping[str, Any]], out: Path, bench: BenchConfig) -> tuple[Path, Path]:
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


def _write_plots(db_path: Path, bench: BenchConfig, rows: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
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


def _write_jobs(records: Sequence[JobRecord], out: Path) -> Path:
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


def _job_key(job: Mapping[str, Any]) -> list[Any]:
    return [job["scenario"], job["planner"], job["objective"], int(job["run"])]


def _record_line(record: JobRecord) -> dict[str, Any]:
    return {"key": _job_key(record.args), "value": record.value, "seconds": record.seconds,
            "pid": record.pid, "host": record.host}


def run_bench(
    bench: BenchConfig,
    out: str | os.PathLike[str],
    options: SweepOptions | None = None,
    *,
    client: Any | None = None,
    plots: bool = True,
) -> BenchResult:
    """Run every job of ``bench`` with :func:`run_sweep` and write all outputs into ``out``.

    ``out`` must be new, empty, or a bench folder of the same bench (:mod:`.outputs`), checked
    before anything runs. Each finished run is appended to ``out/runs.jsonl`` as it ends, so an
    interrupted bench resumes with the runs it had (runs that raised are tried again); the logs,
    the database and the summaries are then written from all runs, each file atomically.
    """
    jobs = bench_jobs(bench)
    target = claim(out, "bench", "--out", fingerprint([{**j, "raw": j["raw"]} for j in jobs]))
    out = target.path
    opts = options or SweepOptions(backend=bench.backend, workers=bench.workers, address=bench.address)
    opts = SweepOptions(backend=opts.backend, workers=opts.workers, address=opts.address, isolate=True,
                        seed_key="seed", progress=opts.progress, description=f"bench {bench.name}")
    runs_log = out / "runs.jsonl"
    cut = jsonlog.repair(runs_log)
    if cut:
        print(f"{runs_log}: cut off a torn last line ({cut} bytes) left by an interrupted run; that run goes again")
    done = {tuple(r["key"]): r for r in jsonlog.read(runs_log, "--out") if "key" in r}
    target.open()
    todo = [i for i, j in enumerate(jobs) if tuple(_job_key(j)) not in done]
    start = _dt.datetime.now()
    t0 = time.perf_counter()

    def log(record: JobRecord) -> None:
        if record.ok:
            jsonlog.append(runs_log, _record_line(record))

    new = run_sweep(bench_job, [jobs[i] for i in todo], opts, client=client, on_record=log)
    seconds = time.perf_counter() - t0
    by_index = dict(zip(todo, new))
    records = []
    for i, job in enumerate(jobs):
        if i in by_index:
            records.append(replace(by_index[i], index=i))
        else:
            r = done[tuple(_job_key(job))]
            records.append(JobRecord(index=i, args=job, value=r["value"], seconds=r.get("seconds"),
                                     pid=r.get("pid"), host=r.get("host")))
    time_limit = max(parse_config(j["raw"]).planner.time for j in jobs)
    logs = _write_logs(bench, records, out, start, seconds, time_limit)
    db = benchlog.write_database(logs, out / "benchmark.db")
    rows = summarize(db, bench)
    _write_summary(rows, out, bench)
    _write_jobs(records, out)
    pngs = _write_plots(db, bench, rows, out) if plots else []
    return BenchResult(out, tuple(logs), db, tuple(records), tuple(rows), tuple(pngs), seconds)
