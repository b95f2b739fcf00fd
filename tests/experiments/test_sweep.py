"""sweep: each job in its own freshly seeded process, records in job order, failures recorded."""

from __future__ import annotations

import os
import sys

import pytest

from ompl_infograsp.experiments import sweep as sw
from ompl_infograsp.errors import ConfigError
from sweep_jobs import crash_probe, rng_probe

SEEDS = [11, 12, 11, 13, 12]
JOBS = [{"seed": s, "n": 4} for s in SEEDS]


@pytest.fixture(scope="module")
def sequential() -> list[sw.JobRecord]:
    return sw.run_sweep(rng_probe, JOBS, sw.SweepOptions(backend="sequential", progress=False))


def _check(records: list[sw.JobRecord]) -> list[tuple[float, ...]]:
    assert [r.index for r in records] == list(range(len(JOBS)))
    assert all(r.ok for r in records), [r.error for r in records]
    assert [r.args["seed"] for r in records] == SEEDS
    assert [r.value["seed"] for r in records] == SEEDS  # the job's own result, in job order
    draws = [tuple(r.value["draws"]) for r in records]
    assert all(len(d) == 4 for d in draws)
    by_seed: dict[int, set] = {}
    for s, d in zip(SEEDS, draws):
        by_seed.setdefault(s, set()).add(d)
    assert all(len(v) == 1 for v in by_seed.values()), "same seed must give the same draws"
    assert len({next(iter(v)) for v in by_seed.values()}) == len(by_seed), "different seeds must differ"
    pids = [r.value["pid"] for r in records]
    assert os.getpid() not in pids
    assert all(r.pid == r.value["pid"] and r.seconds is not None and r.seconds >= 0 for r in records)
    return draws


def test_sequential_runs_each_job_in_a_fresh_process(sequential) -> None:
    _check(sequential)
    assert len({r.pid for r in sequential}) == len(JOBS)


def test_process_pool_matches_sequential(sequential, capfd) -> None:
    records = sw.run_sweep(rng_probe, JOBS, sw.SweepOptions(workers=2, description="rng"))
    assert _check(records) == _check(sequential)
    assert len({r.pid for r in records}) == len(JOBS)  # one job per fresh process
    assert "rng" in capfd.readouterr().err  # the tqdm bar goes to stderr


def test_dask_local_cluster_matches_sequential(sequential) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        worker_pids = set(client.run(os.getpid).values())
        records = sw.run_sweep(rng_probe, JOBS, sw.SweepOptions(backend="dask", progress=False), client=client)
        assert _check(records) == _check(sequential)
        assert len({r.pid for r in records}) == len(JOBS)  # isolated: a fresh process per job
        assert not worker_pids & {r.pid for r in records}
        # by address, not isolated: runs inside the (reused) worker processes
        records = sw.run_sweep(crash_probe, [{"seed": 1}, {"seed": 2, "mode": "raise"}],
                               sw.SweepOptions(backend="dask", address=cluster.scheduler_address,
                                               isolate=False, progress=False))
        assert [r.value for r in records] == [1, None]
        assert records[1].error == "RuntimeError: job 2 failed on purpose"
        assert {r.pid for r in records} <= worker_pids


@pytest.mark.parametrize("options", [
    sw.SweepOptions(workers=2, progress=False),
    sw.SweepOptions(backend="sequential", progress=False),
])
def test_failing_jobs_give_error_records(options) -> None:
    jobs = [{"seed": 1}, {"seed": 2, "mode": "raise"}, {"seed": 3, "mode": "abort"}, {"seed": 4}, {"seed": 5}]
    records = sw.run_sweep(crash_probe, jobs, options)
    assert [r.index for r in records] == [0, 1, 2, 3, 4]
    assert [r.value for r in records] == [1, None, None, 4, 5]
    assert [r.ok for r in records] == [True, False, False, True, True]
    assert records[1].error == "RuntimeError: job 2 failed on purpose"
    assert "crash_probe" in records[1].traceback
    assert records[2].error.startswith("WorkerDied") and "SIGABRT" in records[2].error


def test_options_and_inputs_are_validated(monkeypatch) -> None:
    with pytest.raises(ConfigError):
        sw.SweepOptions(backend="mpi")
    with pytest.raises(ConfigError):
        sw.SweepOptions(workers=0)
    with pytest.raises(ConfigError):
        sw.run_sweep(rng_probe, [{"seed": 1}, {"n": 2}], sw.SweepOptions(progress=False))
    assert sw.run_sweep(rng_probe, [], sw.SweepOptions(progress=False)) == []
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with pytest.raises(sw.MissingDependencyError, match="distributed"):
        sw.run_sweep(rng_probe, JOBS, sw.SweepOptions(backend="dask", address="tcp://127.0.0.1:1"))
