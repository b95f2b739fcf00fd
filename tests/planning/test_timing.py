"""TOPP-RA timing (planning/timing.py): the samples respect the velocity and acceleration limits,
the timed path passes through every waypoint, degenerate paths do not crash, the URDF limits are
read (with the fallback), and ``plan`` writes a timed trajectory.csv."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.planning.timing import LIMIT_SLACK, TimingOptions, time_path, velocity_limits
from ompl_infograsp.run.config import parse_config

ROOT = Path(__file__).resolve().parents[2]


def polyline_distance(q: np.ndarray, path: np.ndarray) -> float:
    """Distance from q to the piecewise-linear path."""
    best = np.inf
    for a, b in zip(path[:-1], path[1:]):
        d = b - a
        u = np.clip(np.dot(q - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(q - (a + u * d))))
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_limits_hold_and_waypoints_are_passed(seed):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-0.6, 0.6, (7, 6)), axis=0)
    v = rng.uniform(0.5, 2.0, 6)
    a = rng.uniform(1.0, 4.0, 6)
    tr = time_path(path, v, a, TimingOptions(dt=0.005))
    tol = 1.0 + 2 * LIMIT_SLACK
    assert np.all(np.abs(tr.qd) <= v * tol) and np.all(np.abs(tr.qdd) <= a * tol)
    assert np.all(np.diff(tr.t) > 0) and tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(tr.duration)
    assert np.all(np.diff(tr.t)[:-1] == pytest.approx(0.005))
    # positions at the waypoints' (gridpoint) times are the waypoints
    assert np.allclose(tr.evaluate(tr.knot_times), path, atol=1e-6)
    assert np.all(np.diff(tr.knot_times) > 0)
    # starts and ends at rest, on the path's ends
    assert np.allclose(tr.q[0], path[0]) and np.allclose(tr.q[-1], path[-1])
    assert np.allclose(tr.qd[[0, -1]], 0.0)
    # the spline stays close to the piecewise-linear path (corners only: knot_step 0.02 rad)
    dev = max(polyline_distance(q, path) for q in tr.q[::5])
    assert dev < 0.01
    # a lower bound: no joint can cover its distance faster than at its velocity limit
    assert tr.duration >= float((np.abs(np.diff(path, axis=0)).sum(axis=0) / v).max()) - 1e-9


def test_degenerate_paths():
    v, a = np.ones(3), np.ones(3)
    one = time_path(np.array([[0.1, 0.2, 0.3]]), v, a, TimingOptions())
    assert one.duration == 0.0 and one.q.shape == (1, 3) and np.all(one.qd == 0)
    assert one.jerk() == {"integrated_squared_jerk": 0.0, "rms_jerk": 0.0}
    same = time_path(np.array([[0.1, 0.2, 0.3]] * 4), v, a, TimingOptions())
    assert same.duration == 0.0 and len(same.t) == 1
    dup = np.array([[0.0, 0, 0], [0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    tr = time_path(dup, v, a, TimingOptions())
    assert len(tr.waypoints) == 3 and np.allclose(tr.evaluate(tr.knot_times), dup[[0, 2, 4]], atol=1e-6)
    # one straight edge, rest to rest: bang-coast-bang, 1 rad at 1 rad/s and 1 rad/s^2 takes 2 s
    line = time_path(np.array([[0.0, 0, 0], [1.0, 0, 0]]), v, a, TimingOptions(dt=0.001))
    assert line.duration == pytest.approx(2.0, rel=0.02)


def test_velocity_limits_from_the_urdf_and_the_fallback():
    robot = load_robot()
    o = TimingOptions(velocity_scale=0.5, default_velocity=0.7)
    lim = velocity_limits(robot, o)
    model = robot.model
    urdf = np.array([model.velocityLimit[model.joints[model.getJointId(n)].idx_v] for n in robot.arm_joint_names])
    assert np.all(urdf > 0) and lim.fallbacks == ()
    assert np.allclose(lim.limits, 0.5 * urdf)
    vl = model.velocityLimit.copy()
    j0 = model.joints[model.getJointId(robot.arm_joint_names[0])].idx_v
    j1 = model.joints[model.getJointId(robot.arm_joint_names[1])].idx_v
    vl[j0], vl[j1] = 0.0, np.inf
    model.velocityLimit = vl
    lim = velocity_limits(robot, o)
    assert lim.fallbacks == tuple(robot.arm_joint_names[:2])
    assert np.allclose(lim.limits[:2], 0.35) and np.allclose(lim.limits[2:], 0.5 * urdf[2:])


@pytest.mark.parametrize("raw,key", [
    ({"acceleration": 0.0}, "timing.acceleration"),
    ({"acceleration": [1.0]}, "timing.acceleration"),
    ({"acceleration": [1.0, -1.0]}, "timing.acceleration[1]"),
    ({"acceleration": "2"}, "timing.acceleration"),
    ({"velocity_scale": 1.5}, "timing.velocity_scale"),
    ({"velocity_scale": 0.0}, "timing.velocity_scale"),
    ({"dt": 0.0}, "timing.dt"),
    ({"dt": 1e-9}, "timing.dt"),                 # 1e11 samples of a 100 s path
    ({"knot_step": 1e-9}, "timing.knot_step"),   # 1e9 knots per radian
    ({"default_velocity": True}, "timing.default_velocity"),
    ({"bogus": 1}, "timing.bogus"),
])
def test_bad_timing_values_name_the_key(raw, key):
    with pytest.raises(ConfigError) as err:
        parse_config({"timing": raw})
    assert err.value.key == key


@pytest.mark.parametrize("raw,key", [({"planner": {"collision_step": 1e-9}}, "planner.collision_step"),
                                     ({"smoothing": {"collision_step": 5e-5}}, "smoothing.collision_step")])
def test_a_collision_step_that_would_hang_the_run_is_refused(raw, key):
    """1e-9 rad meant 4e8 collision checks per 0.4 rad roadmap edge: the run never ended."""
    with pytest.raises(ConfigError) as err:
        parse_config(raw)
    assert err.value.key == key and ">= 0.0001" in err.value.problem
    assert parse_config({"planner": {"collision_step": 1e-4}}).planner.collision_step == 1e-4


def test_limits_that_make_the_path_last_for_ages_are_bad_input_not_a_crash():
    """A near-zero velocity scale timed a 1.6 rad path at 2.3e9 s: sampling it asked numpy for
    142 GiB (MemoryError, or the OOM killer); a near-zero acceleration made TOPP-RA find no
    timing (a RuntimeError traceback). Both are now a ConfigError naming ``timing``."""
    path = np.array([[0.0, 0.0], [1.0, -0.5], [1.6, 0.2]])
    v, a = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    ok = time_path(path, v, a, TimingOptions())
    assert len(ok.t) < 1000
    with pytest.raises(ConfigError) as err:
        time_path(path, v * 1e-9, a, TimingOptions())
    assert err.value.key == "timing" and "samples" in err.value.problem and "1,000,000" in err.value.problem
    with pytest.raises(ConfigError) as err:
        time_path(path, v, a * 1e-9, TimingOptions())           # 8.3e4 s
    assert err.value.key == "timing" and "samples" in err.value.problem
    with pytest.raises(ConfigError) as err:
        time_path(path, v, a * 1e-12, TimingOptions())
    assert err.value.key == "timing" and "TOPP-RA found no timing" in err.value.problem


def test_per_joint_acceleration_needs_one_per_arm_joint():
    o = TimingOptions(acceleration=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert np.array_equal(o.acceleration_limits(6), [1, 2, 3, 4, 5, 6])
    with pytest.raises(ConfigError) as err:
        o.acceleration_limits(7)
    assert err.value.key == "timing.acceleration"
    assert np.array_equal(TimingOptions(acceleration=3).acceleration_limits(2), [3.0, 3.0])


def test_plan_writes_a_timed_trajectory(tmp_path):
    """End to end: ``ompl-infograsp plan configs/default.yaml --out tmp``: trajectory.csv has t,
    every joint's position and the arm joints' velocities and accelerations; t increases by dt;
    the velocities respect the limits in result.json; the first and last rows are the raw path's
    ends; result.json reports before/after smoothing."""
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", "configs/default.yaml", "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    r = json.loads((out / "result.json").read_text())
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    arm = r["arm_joint_names"]
    assert head == ["t", *r["joint_names"], *[f"{n}_vel" for n in arm], *[f"{n}_acc" for n in arm]]
    t = data[:, 0]
    ex = r["execution"]
    dt = r["config"]["timing"]["dt"]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.allclose(np.diff(t)[:-1], dt, rtol=1e-6)
    assert t[-1] == pytest.approx(ex["after"]["duration"], rel=1e-6)
    v = data[:, [head.index(f"{n}_vel") for n in arm]]
    acc = data[:, [head.index(f"{n}_acc") for n in arm]]
    assert np.all(np.abs(v) <= np.array(ex["trajectory"]["velocity_limits"]) * (1 + 2 * LIMIT_SLACK))
    assert np.all(np.abs(acc) <= np.array(ex["trajectory"]["acceleration_limits"]) * (1 + 2 * LIMIT_SLACK))
    q_arm = data[:, [head.index(n) for n in arm]]
    assert np.allclose(q_arm[0], r["path"]["root_arm"]) and np.allclose(q_arm[-1], r["path"]["goal_arm"])
    assert ex["smoothed"] and ex["trajectory"]["samples_collision_free"]
    b, a = ex["before"], ex["after"]
    assert a["objective_cost"] <= b["objective_cost"]
    assert a["joint_path_length"] <= b["joint_path_length"]
    assert a["particle_coverage"] >= b["particle_coverage"]          # keep_coverage (default)
    assert b["joint_path_length"] == r["metrics"]["joint_path_length"]  # metrics: the raw path
    assert len(ex["sensor_positions"]) == len(ex["q"]) + 1              # + the closed grasp
    assert (out / "figure.png").stat().st_size > 0
