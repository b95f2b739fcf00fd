"""robots/scenario_start.py: the scenario start by IK continuation from the pre-grasp."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np

from ompl_infograsp.grasp.pregrasp import find_pregrasp
from ompl_infograsp.run.config import load_config
from ompl_infograsp.run.pipeline import build_setup
from ompl_infograsp.seeding import Stream, generator

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "robots" / "scenario_start.py"
CONFIG = ROOT / "configs" / "x_uncertainty.yaml"


def _script():
    spec = importlib.util.spec_from_file_location("scenario_start", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_start_is_the_pregrasp_moved_back_and_up() -> None:
    mod = _script()
    cfg = load_config(CONFIG)
    setup = build_setup(cfg)
    robot = setup.robot
    cand = find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, generator(cfg.seed, Stream.GRASP),
                         np.array(cfg.robot.start), cfg.grasp_quality)[0]
    q = mod.continuation(setup, cand.q_arm, 0.25, 0.12)
    M0 = robot.frame_placement(robot.full_q(cand.q_arm), robot.palm_frame)
    M = robot.frame_placement(robot.full_q(q), robot.palm_frame)
    expect = M0.translation - 0.25 * M0.rotation[:, 2] + np.array([0.0, 0.0, 0.12])   # side grasp: against the normal
    assert np.linalg.norm(M.translation - expect) < 1e-3
    assert np.allclose(M.rotation, M0.rotation, atol=1e-3)
    assert setup.checker.is_valid_arm(q)


def test_an_unreachable_start_says_how_far_it_got_and_which_joints_stopped_it() -> None:
    proc = subprocess.run([sys.executable, str(SCRIPT), str(CONFIG), "--back", "2.0", "--up", "0"],
                          capture_output=True, text=True, cwd=ROOT)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(lines) == 1, proc.stderr
    assert "did not converge" in lines[0] and "cm of the 200.0 cm" in lines[0] and "--back" in lines[0]
    reached = float(lines[0].split("converge ")[1].split(" cm")[0])
    assert 10.0 < reached < 200.0                      # the UR5 reaches some way back, not 2 m


def test_a_config_without_a_pregrasp_is_one_line(tmp_path) -> None:
    """An object the arm cannot take at the configured approach (default.yaml's 45 deg, object at
    (0.35, 0.2)): the script printed find_pregrasp's traceback; now the ConfigError's line, exit 2."""
    cfg = tmp_path / "near.yaml"
    cfg.write_text("scene: {object: {position: [0.35, 0.2, 0.1]}}\ngrasp: {standoff: 0.05, approach_yaw: 0.7854, candidates: 2}\n"
                   "robot: {start: [-1.0623, -2.1747, 2.4973, -0.3225, 1.2939, 0.0]}\n")
    proc = subprocess.run([sys.executable, str(SCRIPT), str(cfg)], capture_output=True, text=True, cwd=ROOT)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("scenario_start: error: scene.object: no collision-free pre-grasp"), lines[0]


def test_a_config_without_a_pregrasp_exits_2_with_one_line(tmp_path) -> None:
    """An object out of reach: find_pregrasp's ConfigError is the one line on stderr (the key
    and the problem), exit 2, no traceback."""
    text = CONFIG.read_text()
    assert "position: [0.5, 0.1, 0.1]" in text
    cfg = tmp_path / "far.yaml"
    cfg.write_text(text.replace("position: [0.5, 0.1, 0.1]", "position: [3.0, 0.1, 0.1]"))
    proc = subprocess.run([sys.executable, str(SCRIPT), str(cfg)], capture_output=True, text=True, cwd=ROOT)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("scenario_start: error: scene.object: no collision-free pre-grasp")
    assert "out of reach" in lines[0]


def test_the_printed_start_stays_within_the_joint_limits() -> None:
    """A start at a limit that 4-decimal rounding would push out (-0.785398 -> -0.7854, the
    Talos's arm_right_1) is rounded inwards; other values are rounded as usual."""
    mod = _script()
    lo, hi = np.array([-0.785398163, -1.0, 0.0]), np.array([1.570796327, 1.0, 0.123456])
    out = mod.printed(np.array([-0.785398163, 0.12345678, 0.123456]), lo, hi)
    assert out.tolist() == [-0.7853, 0.1235, 0.1234]
    assert np.all(out >= lo) and np.all(out <= hi)
