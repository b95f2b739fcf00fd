"""benchlog: our OMPL-format logs, parsed by OMPL's own readBenchmarkLog into SQLite."""

from __future__ import annotations

import datetime as dt
import math
import re
import sqlite3
from pathlib import Path

import pytest

from ompl_infograsp.experiments import ompl_log as bl
from ompl_infograsp.errors import ConfigError

COLUMNS = [
    "time REAL",
    "solved BOOLEAN",
    "status ENUM",
    "path cost REAL",
    "J mean REAL",
    "J min REAL",
    "particle coverage REAL",
    "path length REAL",
    "milestones INTEGER",
    "collision checks INTEGER",
    "graph states INTEGER",
]


def _experiment(name: str = "reach_cylinder", seed: int = 7, **kw) -> bl.Experiment:
    return bl.Experiment(
        name=name,
        total_time=12.5,
        time_limit=5.0,
        seed=seed,
        memory_limit=4096.0,
        host="node01",
        start_time=dt.datetime(2026, 12, 1, 10, 20, 30),
        setup_info="robot ur5_fivefinger\nbelief k=32",  # no final newline on purpose
        cpu_info="2 cores\n",
        properties={"belief k INTEGER": 32, "objective alpha REAL": 1.5},
        **kw,
    )


def _planners() -> list[bl.PlannerRuns]:
    return [
        bl.PlannerRuns(
            "PRMstar_information",
            runs=[
                {"time": 5.01, "solved": True, "status": 6, "path cost": 3.25, "J mean": 0.125,
                 "J min": 0.05, "particle coverage": 0.75, "path length": 2.5, "milestones": 1234,
                 "collision checks": 98765, "graph states": 1234},
                {"time": 5.02, "solved": False, "status": "Approximate solution", "path cost": math.inf,
                 "J mean": None, "J min": 0.5, "particle coverage": 0.0, "path length": 1.0,
                 "milestones": 900, "collision checks": 50000, "graph states": 900},
            ],
            common={"max_nearest_neighbors": 10, "range": 0.0},
        ),
        bl.PlannerRuns(
            "PRMstar_nominal",
            runs=[
                {"time": 1.5, "solved": True, "status": 6, "path cost": 2.0, "milestones": 10},
                {"time": 2.5, "solved": True, "status": 6, "path cost": 2.5, "milestones": 20,
                 "J mean": 0.9, "J min": -math.inf},
            ],
        ),
    ]


def _db(tmp_path: Path, logs: list[Path]) -> sqlite3.Connection:
    db = bl.write_database(logs, tmp_path / "bench.db")
    return sqlite3.connect(db)


def test_log_roundtrips_through_ompl_readBenchmarkLog(tmp_path: Path) -> None:
    log = bl.write_log(tmp_path / "w0.log", _experiment(), _planners(), COLUMNS)
    lines = log.read_text().splitlines()
    at = lines.index(f"{len(COLUMNS)} properties for each run")
    assert lines[at + 1 : at + 1 + len(COLUMNS)] == sorted(COLUMNS)  # OMPL sorts them
    assert lines[at + 1 + len(COLUMNS)] == "2 runs"
    conn = _db(tmp_path, [log])
    assert conn.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 1
    assert conn.execute("SELECT COUNT(*) FROM plannerConfigs").fetchone()[0] == 2
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4

    run_cols = {row[1]: row[2] for row in conn.execute("PRAGMA table_info(runs)")}
    for spec in COLUMNS:
        col = bl.Column.parse(spec)
        assert run_cols[col.db_name] == col.type, col

    exp = conn.execute(
        "SELECT name, hostname, seed, timelimit, memorylimit, totaltime, runcount, version, date, setup, "
        "beliefk, objectivealpha FROM experiments"
    ).fetchone()
    assert exp == ("reach_cylinder", "node01", "7", 5.0, 4096.0, 12.5, 2, "OMPL " + bl._ompl_version(),
                   "2026-12-01 10:20:30", "robot ur5_fivefinger\nbelief k=32\n", 32, 1.5)

    rows = bl.read_runs(tmp_path / "bench.db")
    assert [r["planner"] for r in rows] == ["PRMstar_information"] * 2 + ["PRMstar_nominal"] * 2
    first, second, third, fourth = rows
    assert first["J_mean"] == 0.125 and first["J_min"] == 0.05 and first["particle_coverage"] == 0.75
    assert first["milestones"] == 1234 and first["collision_checks"] == 98765 and first["graph_states"] == 1234
    assert first["path_cost"] == 3.25 and first["path_length"] == 2.5 and first["time"] == 5.01
    assert first["solved"] == 1 and first["status"] == 6
    assert second["solved"] == 0 and second["status"] == 5
    assert second["path_cost"] is None and second["J_mean"] is None  # inf and None -> NULL
    assert third["J_mean"] is None and third["collision_checks"] is None
    assert fourth["J_mean"] == 0.9 and fourth["milestones"] == 20
    assert fourth["J_min"] is None  # -inf -> NULL too (OMPL's parser would keep the text "-inf")
    assert isinstance(first["milestones"], int) and isinstance(first["time"], float)

    settings = dict(conn.execute("SELECT name, settings FROM plannerConfigs"))
    assert "max_nearest_neighbors = 10" in settings["PRMstar_information"]
    labels = [r[0] for r in conn.execute("SELECT description FROM enums WHERE name='status' ORDER BY value")]
    assert labels == list(bl.OMPL_STATUS_LABELS)
    views = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='view'")}
    assert views == {"bestPlannerConfigs", "bestPlannerConfigsPerExperiment"}


def test_logs_of_several_workers_merge_into_one_database(tmp_path: Path) -> None:
    cols_b = COLUMNS + ["worker INTEGER"]
    runs_b = [bl.PlannerRuns(p.name, [dict(r, worker=1) for r in p.runs]) for p in _planners()]
    log_a = bl.write_log(tmp_path / "w0.log", _experiment(seed=1), _planners(), COLUMNS)
    log_b = bl.write_log(tmp_path / "w1.log", _experiment(seed=2), runs_b, cols_b)
    conn = _db(tmp_path, [log_a, log_b])
    assert conn.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
    # same name, different settings -> separate configs; same name and settings -> shared
    assert conn.execute("SELECT COUNT(*) FROM plannerConfigs").fetchone()[0] == 3
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 8
    seeds = [r[0] for r in conn.execute(
        "SELECT experiments.seed FROM runs JOIN experiments ON experiments.id = runs.experimentid ORDER BY runs.id")]
    assert seeds == ["1"] * 4 + ["2"] * 4
    workers = [r[0] for r in conn.execute("SELECT worker FROM runs ORDER BY id")]
    assert workers == [None] * 4 + [1] * 4
    # append: a third log adds rows, the old ones stay
    bl.write_database([log_a], tmp_path / "bench.db", append=True)
    conn = sqlite3.connect(tmp_path / "bench.db")
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 12
    # no append: replaced
    bl.write_database([log_a], tmp_path / "bench.db")
    conn = sqlite3.connect(tmp_path / "bench.db")
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4


def test_progress_series_reach_the_progress_table(tmp_path: Path) -> None:
    planners = _planners()
    planners[0] = bl.PlannerRuns(
        planners[0].name, planners[0].runs,
        progress=[[{"time": 0.5, "best cost": 4.0}, {"time": 1.0, "best cost": 3.5}], [{"time": 0.5}]],
    )
    log = bl.write_log(tmp_path / "p.log", _experiment(), planners, COLUMNS, ["time REAL", "best cost REAL"])
    conn = _db(tmp_path, [log])
    rows = conn.execute("SELECT runid, time, best_cost FROM progress ORDER BY runid, time").fetchall()
    assert rows == [(1, 0.5, 4.0), (1, 1.0, 3.5), (2, 0.5, None)]


def _skeleton(text: str) -> list[str]:
    """The structure of a log: blocks emptied, numbers -> '#', names -> 'X'."""
    out, in_block = [], False
    for line in text.splitlines():
        if line.startswith("<<<|"):
            in_block = True
            out.append("<<<|")
            continue
        if in_block:
            if line.startswith("|>>>"):
                in_block = False
                out.append("|>>>")
            continue
        line = re.sub(r"^(Experiment|Running on|Starting at) .*", r"\1 X", line)
        line = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", line)
        out.append(line)
    return out


def test_format_matches_a_log_written_by_ompl_benchmark(tmp_path: Path) -> None:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import tools as ot

    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: True)
    start, goal = space.allocState(), space.allocState()
    start[0], start[1], goal[0], goal[1] = 0.1, 0.1, 0.9, 0.9
    ss.setStartAndGoalStates(start, goal)
    bench = ot.Benchmark(ss, "tiny")
    bench.addExperimentParameter("alpha", "REAL", "1.5")
    bench.addPlanner(og.RRTConnect(ss.getSpaceInformation()))
    request = ot.Request(0.05, 100.0, 2)
    request.saveConsoleOutput = False      # OMPL's default writes <host>_<date>.console into the cwd
    bench.benchmark(request)
    bench.saveResultsToFile(str(tmp_path / "ompl.log"))
    ompl_text = (tmp_path / "ompl.log").read_text()

    lines = ompl_text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.endswith(" properties for each run"))
    ompl_cols = lines[i + 1 : i + 1 + int(lines[i].split()[0])]
    n_runs_at = i + 1 + len(ompl_cols)
    common_i = next(k for k, line in enumerate(lines) if line.endswith(" common properties"))
    common = dict(line.split(" = ") for line in lines[common_i + 1 : i])
    parse = {"REAL": float, "INTEGER": int, "BOOLEAN": lambda v: bool(int(v)), "ENUM": int}
    runs = []
    for line in lines[n_runs_at + 1 : n_runs_at + 1 + int(lines[n_runs_at].split()[0])]:
        values = line.split("; ")[:-1]
        runs.append({
            bl.Column.parse(c).name: (parse[c.split()[-1]](v) if v else None) for c, v in zip(ompl_cols, values)
        })
    assert len(runs) == 2 and all(len(r) == len(ompl_cols) == 23 for r in runs)
    ours = bl.format_log(
        bl.Experiment(name="tiny", total_time=0.1, time_limit=0.05, memory_limit=100.0,
                      setup_info="x\n", cpu_info="y\n", properties={"alpha REAL": 1.5}),
        [bl.PlannerRuns("geometric_RRTConnect", runs, common=common)],
        ompl_cols,
    )
    assert _skeleton(ours) == _skeleton(ompl_text)
    # the same data through OMPL's log and through ours: the same runs table
    (tmp_path / "ours.log").write_text(ours)
    tables = []
    for name in ("ompl", "ours"):
        db = bl.write_database([tmp_path / f"{name}.log"], tmp_path / f"{name}.db")
        conn = sqlite3.connect(db)
        tables.append((conn.execute("SELECT * FROM runs").fetchall(),
                       conn.execute("SELECT name, settings FROM plannerConfigs").fetchall(),
                       list(conn.execute("PRAGMA table_info(runs)"))))
        conn.close()
    assert tables[0] == tables[1]


def test_status_labels_are_ompls() -> None:
    from ompl import base as ob

    kinds = list(ob.PlannerStatus.PlannerStatusType)
    count = next(k.value for k in kinds if k.name == "TYPE_COUNT")
    labels = [ob.PlannerStatus(k).asString() for k in kinds if k.value < count]
    assert tuple(labels) == bl.OMPL_STATUS_LABELS
    assert bl.status_index(ob.PlannerStatus.PlannerStatusType.EXACT_SOLUTION) == 6


@pytest.mark.parametrize(
    "make",
    [
        lambda: bl.Column("order", "REAL"),  # SQL keyword: OMPL's ALTER TABLE would fail
        lambda: bl.Column("J-mean", "REAL"),
        lambda: bl.Column("J mean", "FLOAT"),
        lambda: bl.Experiment(name="two words", total_time=1.0, time_limit=1.0),
        lambda: bl.Experiment(name="x", total_time=1.0, time_limit=1.0, setup_info="a\n|>>> b"),
        lambda: bl.format_log(_experiment(), _planners(), COLUMNS + ["j MEAN INTEGER"]),  # case clash
        lambda: bl.format_log(_experiment(), _planners(), ["id INTEGER"]),
        lambda: bl.format_log(_experiment(), _planners(), COLUMNS[:-1]),  # "graph states" unknown
        lambda: bl.format_log(_experiment(), [bl.PlannerRuns("p", [{"milestones": 1.5}])], COLUMNS),
        lambda: bl.format_log(_experiment(), [bl.PlannerRuns("p", [{"status": 10}])], COLUMNS),
        lambda: bl.format_log(_experiment(), [bl.PlannerRuns("p", [{"solved": "yes"}])], COLUMNS),
        lambda: bl.format_log(_experiment(), [], COLUMNS),
    ],
)
def test_bad_input_is_rejected(make) -> None:
    with pytest.raises(ConfigError):
        make()


def test_write_is_atomic(tmp_path: Path) -> None:
    path = tmp_path / "w.log"
    bl.write_log(path, _experiment(), _planners(), COLUMNS)
    before = path.read_text()
    bad = [bl.PlannerRuns("p", [{"milestones": "many"}])]
    with pytest.raises(ConfigError):
        bl.write_log(path, _experiment(name="other"), bad, COLUMNS)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.log"]
    assert before.startswith("OMPL version ") and before.endswith(".\n")
