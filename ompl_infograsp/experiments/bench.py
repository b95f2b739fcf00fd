"""The ``bench`` command's runs: objectives x planners x scenarios x seeds, in OMPL's benchmark format.

The bench YAML is :mod:`.bench_config`'s (:class:`~.bench_config.BenchConfig`); the outputs are
written by :mod:`.bench_report`. Every run is a job of
:func:`ompl_infograsp.experiments.sweep.run_sweep`, in a fresh process (OMPL's RNG is
process-global and seeded once per process), seeded with its own seed; its steps are
:func:`ompl_infograsp.run.pipeline.run`'s. Outputs (``--out DIR``), each written atomically (temporary file + ``os.replace``), into a folder that is new, empty or
this bench's own (never anything else: :mod:`ompl_infograsp.storage.folders`):

* the files of :mod:`.bench_report` (logs, ``benchmark.db``, summaries, plots, ``jobs.json``);
* ``runs.jsonl``: each finished run as it ended (an interrupted bench resumes from it).

Collision checks are the query's own counter (``pipeline.Query.collision_checks``: the validity
checker of the query's SpaceInformation counts its calls); they include every check made through
that ``si`` (planning), not the pre-grasp IK's direct checker calls. Motion-cost calls are the planning
objective's own counter (``InformationGainObjective.motion_cost_calls``); OMPL's C++
``PathLengthOptimizationObjective`` has no counter, so that column is NULL for ``path_length``.
"""

from __future__ import annotations

import datetime as _dt
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from . import ompl_log as benchlog
from ..run.config import parse_config
from ..storage import jsonlog
from ..storage.folders import claim, fingerprint
from .bench_config import BenchConfig, bench_jobs
from .bench_report import STATUS_LABEL, summarize, write_jobs, write_logs, write_plots, write_summary
from .sweep import BACKENDS, JobRecord, SweepOptions, run_sweep

__all__ = ["BACKENDS", "BenchResult", "bench_job", "run_bench"]


def bench_job(scenario: str, planner: str, objective: str, run: int, seed: int, raw: Mapping[str, Any]) -> dict[str, Any]:
    """Plan one run of the bench in this process (OMPL seeded here, once) and return its metrics.

    The returned dict maps :data:`~.bench_report.RUN_COLUMNS` names (without type) to values.
    """
    from ..run import pipeline
    from ..seeding import quiet_ompl, seed_ompl

    t0 = time.perf_counter()
    cfg = parse_config(dict(raw))
    quiet_ompl()
    seed_ompl(cfg.seed)
    outcome = pipeline.run(cfg, execute=False)   # the planner is benchmarked, not the smoothing
    plan, ev, terms = outcome.plan, outcome.evaluation, outcome.objective_terms
    checks = outcome.query.collision_checks
    calls = getattr(outcome.objective, "motion_cost_calls", None)
    has_path = plan.status != "failed"
    return {
        "time": float(plan.planning_time),
        "total time": time.perf_counter() - t0,
        "solved": plan.status == "exact",
        "approximate solution": plan.status == "approximate",
        "status": STATUS_LABEL.get(plan.status, "Unknown status"),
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

    try:
        new = run_sweep(bench_job, [jobs[i] for i in todo], opts, client=client, on_record=log)
    except BaseException:              # Ctrl-C before the first run ended: no folder left
        target.discard_if_unused(("runs.jsonl",))
        raise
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
    logs = write_logs(bench, records, out, start, seconds, time_limit)
    db = benchlog.write_database(logs, out / "benchmark.db")
    rows = summarize(db, bench)
    write_summary(rows, out, bench)
    write_jobs(records, out)
    pngs = write_plots(db, bench, rows, out) if plots else []
    return BenchResult(out, tuple(logs), db, tuple(records), tuple(rows), tuple(pngs), seconds)
