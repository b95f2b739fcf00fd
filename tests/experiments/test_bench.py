"""The bench command end to end: a tiny bench, its OMPL database read back with sqlite3, and the
parallel path (a local Dask cluster of 2 workers) giving the same database as the sequential run."""

from __future__ import annotations

import csv
import math
import sqlite3
from pathlib import Path

import pytest

from ompl_infograsp.experiments import bench as B
from ompl_infograsp.experiments import bench_config as BC
from ompl_infograsp.experiments import bench_report as BR
from ompl_infograsp import cli
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.experiments.sweep import SweepOptions

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "configs" / "bench_tiny.yaml"
OUR_COLUMNS = {c.rsplit(" ", 1)[0].replace(" ", "_") for c in BR.RUN_COLUMNS}


def _rows(db: Path) -> list[dict]:
    conn = sqlite3.connect(db)
    conn.row_factory = sqlite3.Row
    try:
        return [dict(r) for r in conn.execute(
            "SELECT e.name AS experiment, p.name AS planner, r.* FROM runs r "
            "JOIN plannerConfigs p ON p.id = r.plannerid JOIN experiments e ON e.id = r.experimentid")]
    finally:
        conn.close()


def _content(db: Path) -> list[tuple]:
    """Run rows without ids and timings, in a canonical order (the job order may differ)."""
    skip = {"id", "experimentid", "plannerid", *BR.TIME_COLUMNS}
    rows = [tuple(sorted((k, v) for k, v in r.items() if k not in skip)) for r in _rows(db)]
    return sorted(rows, key=repr)


@pytest.fixture(scope="module")
def sequential(tmp_path_factory) -> tuple[B.BenchResult, Path]:
    out = tmp_path_factory.mktemp("bench_seq")
    assert cli.main(["bench", str(TINY), "--out", str(out), "--workers", "1", "--backend", "sequential"]) == 0
    return BC.load_bench(TINY), out


def test_tiny_bench_database(sequential) -> None:
    bench, out = sequential
    db = out / "benchmark.db"
    assert db.is_file() and (out / "tiny_x.log").is_file()
    rows = _rows(db)
    n = len(bench.objectives) * len(bench.planners) * bench.runs
    assert n == 8 and len(rows) == n
    conn = sqlite3.connect(db)
    try:
        cols = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
        names = {r[0] for r in conn.execute("SELECT name FROM plannerConfigs")}
        (n_exp,) = conn.execute("SELECT COUNT(*) FROM experiments").fetchone()
        settings = [r[0] for r in conn.execute("SELECT settings FROM plannerConfigs")]
    finally:
        conn.close()
    assert OUR_COLUMNS <= cols
    assert names == {"PRM_information", "PRM_path_length", "PRMstar_information", "PRMstar_path_length"}
    assert n_exp == 1
    assert all("max_milestones" in s for s in settings)
    for r in rows:
        assert r["error"] is None
        assert r["solved"] in (0, 1) and r["approximate_solution"] in (0, 1)
        assert r["time"] > 0 and r["total_time"] >= r["time"]
        assert r["seed"] in (1, 2)
        assert r["graph_states"] == 150  # the max_milestones override reached the planner
        assert r["collision_checks"] > 0
        if r["best_cost"] is not None:
            assert 0.0 <= r["particle_coverage"] <= 1.0
            assert 0.0 <= r["J_min"] <= r["J_mean"] <= 1.0
            assert r["solution_length"] > 0 and r["palm_length"] > 0
            assert math.isfinite(r["best_cost"]) and r["best_cost"] > 0
        if r["planner"].endswith("_information"):
            assert r["motion_cost_calls"] > 0
        else:
            assert r["motion_cost_calls"] is None  # OMPL's C++ path-length objective: no counter
    assert any(r["solved"] for r in rows)


def test_tiny_bench_summary_and_plots(sequential) -> None:
    bench, out = sequential
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and set(rows[0]) == set(BR.SUMMARY_FIELDS)
    for r in rows:
        assert r["runs"] == "2" and 0.0 <= float(r["success_rate"]) <= 1.0 and float(r["time_mean"]) > 0
    md = (out / "summary.md").read_text()
    assert "| tiny_x | PRMstar | information |" in md
    for name in ("time.png", "coverage.png", "success.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_dask_two_workers_same_database(sequential, tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    bench, out_seq = sequential
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert cli.main(["bench", str(TINY), "--out", str(tmp_path), "--workers", "1", "--backend", "dask",
                         "--address", cluster.scheduler_address]) == 0
    assert _content(tmp_path / "benchmark.db") == _content(out_seq / "benchmark.db")


def test_jobs_are_seeded_independently() -> None:
    bench = BC.load_bench(TINY)
    jobs = BC.bench_jobs(bench)
    assert len(jobs) == 8
    assert sorted({j["seed"] for j in jobs}) == [1, 2]
    for j in jobs:
        assert j["raw"]["seed"] == j["seed"]
        assert j["raw"]["planner"]["max_milestones"] == 150
        assert j["raw"]["planner"]["type"] == f"geometric::{j['planner']}"
        assert j["raw"]["objective"]["name"] == j["objective"]


@pytest.mark.parametrize(
    ("raw", "key"),
    [
        ({"scenarios": [{"config": {}}], "planners": ["NoSuch"]}, "planners"),
        ({"scenarios": [{"config": {}}], "objectives": ["cheap"]}, "objectives"),
        ({"scenarios": []}, "scenarios"),
        ({"scenarios": ["does_not_exist.yaml"]}, "scenarios[0]"),
        ({"scenarios": [{"config": {"belief": {"k": 0}}}]}, "scenarios[0] (inline): belief.k"),
        ({"scenarios": [{"config": {}}], "runs": 0}, "runs"),
        ({"scenarios": [{"config": {}}], "bogus": 1}, "bogus"),
        ({"scenarios": [{"config": {}}], "overrides": {"nope": {}}}, "overrides.nope"),
    ],
)
def test_bad_bench_config(raw, key, tmp_path) -> None:
    with pytest.raises(ConfigError) as err:
        BC.parse_bench(raw, base_dir=tmp_path)
    assert err.value.key == key


def test_dask_without_address_is_a_config_error(tmp_path) -> None:
    assert cli.main(["bench", str(TINY), "--out", str(tmp_path), "--workers", "1", "--backend", "dask"]) == 2
    assert not any(tmp_path.iterdir())
