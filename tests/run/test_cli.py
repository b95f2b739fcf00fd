"""The ``ompl-infograsp plan`` command end to end, and its handling of bad input (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from ompl_infograsp.grasp.quality import judge_robot_grasp
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Cylinder

ROOT = Path(__file__).resolve().parents[2]
X = ROOT / "configs" / "x_uncertainty.yaml"


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ompl_infograsp", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("run") / "x"
    raw = yaml.safe_load(X.read_text())
    raw["planner"]["max_milestones"] = 1000
    cfg = out.parent / "x.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    p = cli("plan", str(cfg), "--out", str(out), "--seed", "3")
    assert p.returncode == 0, p.stderr[-3000:]
    return out, json.loads((out / "result.json").read_text())


def test_result_json_is_self_describing(planned):
    out, r = planned
    assert r["status"] == "exact"
    assert r["config"]["seed"] == 3 and r["config"]["planner"]["max_milestones"] == 1000
    nq = r["robot"]["nq"]
    assert nq == 21 and len(r["joint_names"]) == 21
    q = np.array(r["path"]["q"])
    assert q.shape[1] == 21 and len(q) >= 2
    assert np.allclose(q[0, :6], r["path"]["root_arm"]) and np.allclose(q[-1, :6], r["path"]["goal_arm"])
    assert len(r["grasp"]["q"]) == 21
    assert len(r["particles"]) == 32 and all(len(p) == 7 for p in r["particles"])
    assert np.allclose(r["particles"][0][:3], r["config"]["scene"]["object"]["position"])
    assert r["object"]["radius"] == 0.04 and r["observation"]["d_max"] == 0.015
    names = [s["name"] for s in r["sensors"]]
    assert {"thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip"} <= set(names)
    sp = np.array(r["sensor_positions"])
    assert sp.shape == (len(q) + 1, len(names), 3)  # reach waypoints, then the closed grasp
    assert len(r["palm_positions"]) == len(q) + 1
    j = np.array(r["J_along_path"])
    assert len(j) == len(r["path"]["milestones_arm"]) - 1 and np.all((j > 0) & (j <= 1))
    assert 0.0 <= r["metrics"]["particle_coverage"] <= 1.0
    assert r["objective"]["name"] == "information" and r["objective"]["cost"] > 0
    for f in ("result.json", "trajectory.csv", "figure.png", "view.html"):
        assert (out / f).stat().st_size > 0, f
    # the grasp criterion, recomputed here from the recorded closed grasp and p^1
    crit = r["grasp"]["criterion"]
    x, y, z, qx, qy, qz, qw = r["particles"][0]
    rot = pin.Quaternion(qw, qx, qy, qz).toRotationMatrix()
    v = judge_robot_grasp(load_robot(), np.array(r["sensor_positions"][-1]), rot, np.array([x, y, z]), Cylinder(0.04, 0.2))
    assert crit["success"] is v.success and crit["reason"] == v.reason and crit["touching"] == list(v.touching)
    assert crit["max_penetration"] == pytest.approx(v.max_penetration, abs=1e-9)
    assert crit["success"] is r["grasp_candidates"][0]["grasp_ok"]        # the goal's closing, again
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == r["execution"]["trajectory"]["samples"] + 1 and rows[0].startswith("t,")


def test_config_in_result_json_replans_the_same_path(planned, tmp_path):
    """result.json's validated config (sampler included) is a complete run config: planning from
    it again gives the very same path (seeded OMPL RNG, numpy Generators)."""
    _, r = planned
    assert r["config"]["sampler"]["type"] == "belief"
    cfg = tmp_path / "again.yaml"
    cfg.write_text(yaml.safe_dump(r["config"]))
    out = tmp_path / "again"
    p = cli("plan", str(cfg), "--out", str(out))
    assert p.returncode == 0, p.stderr[-3000:]
    again = json.loads((out / "result.json").read_text())
    assert again["config"] == {**r["config"], "output": again["config"]["output"]}
    assert again["path"]["q"] == r["path"]["q"]
    assert again["objective"]["cost"] == r["objective"]["cost"]


def test_rerun_replaces_folder_and_leaves_no_temporaries(planned):
    out, _ = planned
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []


BAD = [
    ("belief.k", {"belief": {"k": 0}}),
    ("belief.std", {"belief": {"std": [-0.01, 0.0, 0.0]}}),
    ("belief.std", {"belief": {"std": [0.01, 0.0]}}),
    ("belief.std[0]", {"belief": {"std": [".nan", 0.0, 0.0]}}),
    ("observation.d_max", {"observation": {"d_max": 0.0}}),
    ("observation.lambda", {"observation": {"lambda": -1.0}}),
    ("observation.eta", {"observation": {"eta": "big"}}),
    ("planner.type", {"planner": {"type": "geometric::Nope"}}),
    ("planner.time", {"planner": {"time": -1}}),
    ("planner.range", {"planner": {"type": "geometric::PRM", "range": 0.2}}),
    ("objective.name", {"objective": {"name": "magic"}}),
    ("objective.beta", {"objective": {"beta": -2}}),
    ("robot.description", {"robot": {"description": "no_such_robot"}}),
    ("scene.object.radius", {"scene": {"object": {"radius": 0}}}),
    ("scene.object", {"scene": {"object": {"position": [3.0, 0.0, 0.1]}}}),
    ("robot.start", {"robot": {"start": [0.0, 0.6, 0.0, 0.0, 0.0, 0.0]}}),
    ("belief.colour", {"belief": {"colour": "blue"}}),
    ("seed", {"seed": "one"}),
    ("scene.object.shape", {"scene": {"object": {"shape": "torus"}}}),
    ("sampler.type", {"sampler": {"type": "gaussian"}}),
    ("sampler.fraction", {"sampler": {"fraction": 1.5}}),
    ("sampler.joint_std", {"sampler": {"joint_std": -0.1}}),
    ("sampler.spread", {"sampler": {"spread": 2.0}}),
]


def _merge(base: dict, patch: dict) -> dict:
    out = dict(base)
    for k, v in patch.items():
        out[k] = _merge(base.get(k, {}) or {}, v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


@pytest.mark.parametrize("key,patch", BAD, ids=[f"{k}-{i}" for i, (k, _) in enumerate(BAD)])
def test_bad_config_exits_2_naming_the_key(tmp_path, key, patch):
    raw = _merge(yaml.safe_load(X.read_text()), patch)
    if key == "belief.std[0]":
        raw["belief"]["std"][0] = float("nan")
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    p = cli("plan", str(cfg), "--out", str(out))
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    lines = [l for l in p.stderr.splitlines() if "leaked" not in l and not l.startswith(" - ") and "nanobind" not in l and "refleaks" not in l]
    assert len(lines) == 1 and key in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert not out.exists(), "nothing may be written for bad input"


def test_missing_config_file_and_bad_yaml(tmp_path):
    p = cli("plan", str(tmp_path / "nope.yaml"))
    assert p.returncode == 2 and "config" in p.stderr and "Traceback" not in p.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("belief: [unclosed\n")
    p = cli("plan", str(bad))
    assert p.returncode == 2 and "not valid YAML" in p.stderr


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    cmd = "python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]' && .venv/bin/python -m pytest"
    assert cmd in readme and cmd in ci
    assert "ompl-infograsp plan configs/default.yaml" in readme


def test_real_run_view_renders_in_headless_chromium(planned, tmp_path):
    """The view.html of a planned run (not a synthetic one) shows the 3D scene."""
    from test_viz import _bluish, _chromium, _load_rgb, _near, screenshot

    from ompl_infograsp.viz.figure import TABLE_COLOR, TRACE_COLOR
    from ompl_infograsp.viz.html import SCENE_BACKGROUND

    if _chromium() is None:
        pytest.skip("no chromium binary on PATH (Debian: apt-get install -y chromium)")
    out, _ = planned
    img = _load_rgb(screenshot(out / "view.html", tmp_path / "view.png", fragment="#frame=last"))
    plot = img[60:580, 150:1000]
    assert 0.3 < (~_near(plot, SCENE_BACKGROUND, 4)).mean() < 0.98, "the 3D scene is (nearly) empty"
    assert _near(plot, TABLE_COLOR, 30).sum() > 2000, "table not drawn"
    assert _bluish(plot).sum() > 300, "particle cylinders not drawn"
    assert _near(plot, TRACE_COLOR, 20).sum() > 100, "fingertip traces not drawn"


def test_readme_python_example_is_the_example_script():
    """Every statement of the README's Python example is in examples/plan_in_python.py (which
    tests/test_leaks.py runs), so the README's code runs as printed."""
    readme = (ROOT / "README.md").read_text()
    block = readme.split("Use it from Python", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    script = " ".join((ROOT / "examples" / "plan_in_python.py").read_text().split())
    for stmt in block.split("\n"):
        code = " ".join(stmt.split("#", 1)[0].split())
        if code:
            assert code in script, code


@pytest.mark.parametrize("start, says", [([0.0, 0.6, 0.0, 0.0, 0.0, 0.0], "in collision (upper_arm_link_0-table)"),
                                         ([0.0, -1.0, 7.0, 0.0, 0.0, 0.0], "elbow_joint = 7 outside")])
def test_a_bad_start_says_what_collides_or_which_joint(tmp_path, start, says):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml.safe_dump({"robot": {"start": start}}))
    p = cli("plan", str(cfg), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "robot.start: " in p.stderr and says in p.stderr, p.stderr
    assert not (tmp_path / "o").exists()


def test_a_failed_or_approximate_plan_says_why(tmp_path):
    """20 PRM milestones cannot connect the default scene's start and goal: exit 1, and the line
    said 'failed: ..., cost None, ...; particle coverage None'; it now says that no path was found
    within which budget. An approximate path (RRT* for 0.2 s) says how far short of the goal it
    ends and that no grasp was closed (it said nothing of it)."""
    raw = yaml.safe_load((ROOT / "configs" / "default.yaml").read_text())
    raw["planner"]["max_milestones"] = 20
    raw["output"] = {"figure": False, "html": False}
    cfg = tmp_path / "few.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    p = cli("plan", str(cfg), "--out", str(tmp_path / "few"))
    line = p.stdout.strip().splitlines()[-1]
    assert p.returncode == 1, p.stderr[-2000:]
    assert line.startswith("failed: no path from the start to the goal: information with PRM found none"), line
    assert "planner.max_milestones 20" in line and "does not connect" in line and "None" not in line, line
    assert json.loads((tmp_path / "few" / "result.json").read_text())["status"] == "failed"

    from ompl_infograsp.cli import summary_line
    res = {"status": "approximate", "planner": {"name": "RRTstar", "milestones": 155, "time": 0.2},
           "timing": {"planning": 0.2}, "objective": {"name": "information", "cost": 1.5},
           "metrics": {"particle_coverage": 0.0}, "grasp": {"criterion": None},
           "path": {"milestones_arm": [[0.0] * 6, [0.3, 0.4, 0, 0, 0, 0]], "goal_arm": [0.3, 0.4, 1.2, 0, 0, 0]}}
    fmt = {"status": "failed", "planner": {"name": "FMT", "milestones": 1002, "time": 10.0, "ompl_status": "Timeout"},
           "timing": {"planning": 12.3}, "objective": {"name": "information"}, "metrics": {},
           "config": {"planner": {"max_edge": 0.4}}}
    assert "planner.max_edge 0.4 rad makes every longer motion invalid" in summary_line(fmt, "o")
    line = summary_line(res, "out/x")
    assert line.startswith("approximate: information with RRTstar") and "ends 1.200 rad" in line, line
    assert "no grasp was closed" in line, line
    from ompl_infograsp.cli import plan_exit_code
    assert [plan_exit_code(s) for s in ("exact", "approximate", "failed")] == [0, 1, 1]   # approximate was 0
