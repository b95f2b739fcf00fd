"""Closed-loop trials end to end, resume, statistics, and the cached-roadmap re-plan."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from ompl_infograsp.storage import jsonlog
from ompl_infograsp.run import pipeline
from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.run.config import load_config
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.pregrasp import find_pregrasp
from ompl_infograsp.planning.objective import make_objective
from ompl_infograsp.planning.planner import RoadmapSession
from ompl_infograsp.planning.roadmap import Roadmap
from ompl_infograsp.planning.space import dense_path
from ompl_infograsp.seeding import generator, quiet_ompl, seed_ompl
from ompl_infograsp.experiments.sweep import SweepOptions, run_sweep
from ompl_infograsp.experiments.trial_summary import read_trials, sign_test, wilson_interval
from ompl_infograsp.experiments.trials import parse_objectives, run_trial_job, run_trials, trial_seed
from trial_records import strip_times

CONFIG = "benchmarks/trials_x_uncertainty/config.yaml"  # frozen copy of the trial config
OBJECTIVES = ("information", "nominal", "path_length")
MILESTONES = 150


def _small_cfg():
    cfg = load_config(CONFIG)
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, max_milestones=MILESTONES),
                               trials=dataclasses.replace(cfg.trials, max_replans=2))


@pytest.fixture(scope="module")
def trial_records(tmp_path_factory):
    """The same trial (seed) twice, each in a fresh process (OMPL's RNG is per process)."""
    jsonl = tmp_path_factory.mktemp("trials") / "trials.jsonl"
    cfg = _small_cfg()
    job = dict(cfg=cfg, index=0, seed=trial_seed(cfg.seed, 0), objectives=OBJECTIVES)
    logged = []

    def log(record):  # as run_trials does: the parent appends each finished trial
        if not logged:
            jsonlog.append(jsonl, record.value)
        logged.append(record.index)

    recs = run_sweep(run_trial_job, [job, dict(job)],
                     SweepOptions(backend="processes", workers=2, progress=False), on_record=log)
    assert all(r.ok for r in recs), [r.error for r in recs]
    assert sorted(logged) == [0, 1]  # on_record saw every record, in this process
    return [r.value for r in recs], jsonl


def test_trial_end_to_end(trial_records):
    (rec, again), jsonl = trial_records
    assert rec["milestones"] >= MILESTONES - 1 and rec["edges"] > 0
    assert len(rec["true_position"]) == 3 and rec["initial_offset"] >= 0
    assert set(rec["results"]) == set(OBJECTIVES)
    for name, r in rec["results"].items():
        assert r["objective"] == name
        assert isinstance(r["success"], bool) and isinstance(r["success_first_closing"], bool)
        assert r["outcome"] in ("success", "replan_limit", "grasp_failed", "plan_failed", "no_pregrasp")
        assert r["success"] == (r["outcome"] == "success")
        assert isinstance(r["contacts"], int) and r["contacts"] >= 0
        assert 0 <= r["replans"] <= 2
        # one belief update per contact that led to a re-plan and per failed closing
        assert len(r["pose_errors"]) <= r["contacts"] + r["closings"]
        assert all(e >= 0 for e in r["pose_errors"])
        assert r["plan_time_first"] > 0 and r["plan_time_total"] >= r["plan_time_first"]
    # same seed -> same result (two processes)
    assert strip_times(rec) == strip_times(again)
    # the parent appended its line to trials.jsonl
    assert list(read_trials(jsonl)) == [0]


def test_run_trials_resumes_without_rerunning(trial_records, tmp_path):
    (rec, _), _ = trial_records
    raw = yaml.safe_load(open(CONFIG))
    raw["planner"]["max_milestones"] = MILESTONES
    cfg_path = tmp_path / "cfg.yaml"
    cfg_path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    out.mkdir()
    # an earlier, interrupted sweep: one finished trial and a truncated line
    (out / "trials.jsonl").write_text(json.dumps(rec) + "\n" + json.dumps(rec)[:40])  # no marker: an earlier version's folder
    assert run_trials(cfg_path, 1, out, OBJECTIVES, replans=2) == 0  # nothing left to run: must not start a job
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 1
    for name in OBJECTIVES:
        s = summary["objectives"][name]
        assert s["n"] == 1
        assert s["success_within_replans"] == float(rec["results"][name]["success"])
    for f in ("trials.csv", "summary.md", "summary.png"):
        assert (out / f).stat().st_size > 0
    with pytest.raises(ConfigError):
        parse_objectives("information,bogus")
    with pytest.raises(ConfigError):
        run_trials(cfg_path, 0, out, OBJECTIVES)


def test_wilson_interval():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_sign_test_against_hand_computation():
    # 8 vs 1 discordant pairs: P(X >= 8 | n = 9, p = 1/2) = (9 + 1) / 512, two-sided doubles it
    assert sign_test(8, 1) == pytest.approx(20 / 512)
    assert sign_test(0, 0) == 1.0 and sign_test(3, 3) == pytest.approx(1.0)


def test_replan_path_valid_and_cost_matches_objective():
    cfg = _small_cfg()
    quiet_ompl()
    try:
        seed_ompl(cfg.seed)
    except RuntimeError:  # another test seeded this process: only repeatability is lost
        pass
    setup = pipeline.build_setup(cfg)
    robot = setup.robot
    q0 = pipeline.start_configuration(cfg, setup)
    belief = pipeline.sample_belief(cfg, setup.scene)
    qg = np.asarray(find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, generator(1, 2), q0)[0].q_arm)
    problem = pipeline.make_problem(cfg, setup, belief, q0, qg)
    pdef = pipeline.problem_definition(setup.si, q0, qg, make_objective("path_length", setup.si, problem, cfg.weights))
    session = RoadmapSession(setup.si, pdef, cfg.planner)
    session.grow(MILESTONES, 60.0)
    rm = Roadmap.from_planner(session.planner, setup.si, setup.hand, cfg.weights, robot.arm_lower, robot.arm_upper)
    first = rm.query("information", problem, make_objective("information", setup.si, problem, cfg.weights), setup.checker)
    assert first.status == "exact"
    # belief update stand-in: p^1 moved 1.5 cm along x; new root part-way along the first path
    moved = pin.SE3(belief.rotations[0], belief.translations[0] + np.array([0.015, 0.0, 0.0]))
    rot = np.array(belief.rotations)
    tr = np.array(belief.translations) + np.array([0.015, 0.0, 0.0])
    new_belief = belief.with_particles(rot, tr, belief.weights)
    scene = setup.scene.with_object_pose(moved)
    checker = CollisionChecker(robot, scene)
    dense = dense_path(first.path, 0.01)
    # the roadmap depends on what drew from OMPL's process-wide RNG before this test: take the
    # valid waypoint nearest the middle of the first path as the new root
    order = sorted(range(len(dense)), key=lambda i: abs(i - len(dense) // 2))
    root = dense[next(i for i in order if checker.is_valid_arm(dense[i]))]
    goal = np.asarray(find_pregrasp(robot, scene, checker, cfg.grasp, generator(1, 3), root)[0].q_arm)
    prob2 = pipeline.make_problem(cfg, setup, new_belief, root, goal)
    for name in OBJECTIVES:
        obj = make_objective(name, setup.si, prob2, cfg.weights)
        res = rm.query(name, prob2, obj if name != "path_length" else None, checker)
        assert res.status == "exact", name
        assert np.array_equal(res.path[0], root) and np.array_equal(res.path[-1], goal)
        fine = dense_path(res.path, 0.01)
        assert np.max(np.abs(np.diff(fine, axis=0))) <= 0.01 + 1e-12
        assert all(checker.is_valid_arm(q) for q in fine), name
        if name == "path_length":
            own = float(np.linalg.norm(np.diff(res.path, axis=0), axis=1).sum())
        else:
            own = float(sum(obj.edge_cost(a, b) for a, b in zip(res.path[:-1], res.path[1:])))
        assert math.isclose(res.cost, own, rel_tol=1e-9), (name, res.cost, own)
        assert res.seconds < 5.0


def test_trials_smooth_executes_shorter_paths():
    """trials.smooth: every planned path is smoothed under its own objective before execution;
    the smoothing never lengthens it (cost-aware shortcuts of a collision-free path)."""
    cfg = _small_cfg()
    cfg = dataclasses.replace(cfg, trials=dataclasses.replace(cfg.trials, smooth=True))
    job = dict(cfg=cfg, index=0, seed=trial_seed(cfg.seed, 0), objectives=OBJECTIVES)
    (rec,) = run_sweep(run_trial_job, [job], SweepOptions(backend="processes", workers=1, progress=False))
    assert rec.ok, rec.error
    for name in OBJECTIVES:
        lengths = rec.value["results"][name]["smoothed_joint_length"]
        assert lengths, name
        assert all(smoothed <= raw + 1e-9 for raw, smoothed in lengths), (name, lengths)
    assert any(smoothed < 0.95 * raw for r in rec.value["results"].values()
               for raw, smoothed in r["smoothed_joint_length"])
