"""The top grasp (``grasp.approach: top``): the pre-grasp pose above the object, the closing
direction across its narrower side, the criterion-checked candidate order, and the shipped
``configs/wide_box_top.yaml`` planned and closed end to end."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.errors import ConfigError
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.pregrasp import (find_pregrasp, pregrasp_pose, reach_in, top_closing_yaw,
                                            top_pregrasp_pose)
from ompl_infograsp.grasp.quality import GripperCriterion, judge_gripper_grasp, judge_robot_grasp
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Box, Cylinder, Sphere
from ompl_infograsp.model.shapes import load_mesh, narrowest_horizontal
from ompl_infograsp.run.config import load_config
from ompl_infograsp.run.pipeline import build_setup

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "objects"))
import generate_objects as gen  # noqa: E402

WIDE = ROOT / "configs" / "wide_box_top.yaml"


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def wide():
    cfg = load_config(WIDE)
    return cfg, build_setup(cfg)


def _coal_distance(shape, pose: pin.SE3, point: np.ndarray) -> float:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(coal.Sphere(0.0), coal.Transform3s(np.eye(3), point), shape.to_coal(),
                               coal.Transform3s(np.ascontiguousarray(pose.rotation), np.ascontiguousarray(pose.translation)),
                               req, coal.DistanceResult()))


def test_option_is_validated():
    assert GraspOptions().approach == "side"
    with pytest.raises(ConfigError) as e:
        GraspOptions(approach="bottom")
    assert e.value.key == "grasp.approach"


@pytest.mark.parametrize("flip", [False, True])
def test_box_pose_by_hand(flip):
    """A 6 cm box on the table: the palm 5 cm above its top (z = 0.11), over its centre, normal
    down, x along the closing yaw (flipped: reversed), right-handed."""
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.4), np.array([0.5, 0.1, 0.03]))
    T = top_pregrasp_pose(pose, Box((0.07, 0.22, 0.06)), 0.4, 0.05, flip)
    R = T.rotation
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
    assert np.allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
    s = -1.0 if flip else 1.0
    assert np.allclose(R[:, 0], s * np.array([math.cos(0.4), math.sin(0.4), 0.0]), atol=1e-12)
    assert np.allclose(T.translation, [0.5, 0.1, 0.11], atol=2e-5)


def test_mug_pose_clears_the_rim():
    """The mug (its centroid in the cavity, 3.15 cm from the inner wall): the palm is on the
    vertical through the volume centroid, the stand-off above the rim (the mesh's highest vertex,
    12 cm), and no closer than the stand-off to the mesh (coal)."""
    mug = load_mesh(str(ROOT / "objects" / "mug.obj"))
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 1.0), np.array([0.45, -0.05, 0.06]))
    T = top_pregrasp_pose(pose, mug, 0.0, 0.03)
    centre = pose.rotation @ mug.centroid + pose.translation
    assert np.allclose(T.translation[:2], centre[:2], atol=1e-12)
    top = float(np.max(mug.triangles.reshape(-1, 3) @ pose.rotation.T[:, 2] + pose.translation[2]))
    assert top == pytest.approx(0.12, abs=1e-6)
    assert T.translation[2] == pytest.approx(top + 0.03, abs=1e-9)
    assert _coal_distance(mug, pose, T.translation) >= 0.03 - 1e-9


def test_sphere_pose_by_coal():
    """A sphere (convex, its top on the centroid's vertical): coal's distance from the palm to
    it is the stand-off, and the two rules agree."""
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.1), np.array([0.4, 0.0, 0.05]))
    T = top_pregrasp_pose(pose, Sphere(0.05), 0.0, 0.04)
    assert np.allclose(T.translation, [0.4, 0.0, 0.14], atol=2e-5)
    assert _coal_distance(Sphere(0.05), pose, T.translation) == pytest.approx(0.04, abs=2e-5)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_closing_yaw_spans_the_narrow_side(robot, yaw):
    """Closing across the short side (a box's x for size (0.07, 0.22), its y for (0.22, 0.07)),
    pointing away from the base (cos > 0 against the base -> object direction); a cylinder
    closes along the base -> object direction."""
    t = np.array([0.5, 0.1, 0.03])
    base_yaw = math.atan2(0.1, 0.5)          # the UR5's base is at the origin
    for size, axis in (((0.07, 0.22, 0.06), 0), ((0.22, 0.07, 0.06), 1)):
        R = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
        c = top_closing_yaw(robot, pin.SE3(R, t), Box(size))
        d = np.array([math.cos(c), math.sin(c), 0.0])
        assert abs(abs(float(d @ R[:, axis])) - 1.0) < 1e-9
        assert math.cos(c - base_yaw) >= 0.0
    assert top_closing_yaw(robot, pin.SE3(np.eye(3), t), Cylinder(0.04, 0.2)) == pytest.approx(base_yaw)


def test_side_grasp_of_the_low_box_is_refused_with_a_hint(wide):
    cfg, setup = wide
    side = dataclasses.replace(cfg.grasp, approach="side", approach_yaw=0.7854)
    with pytest.raises(ConfigError) as e:
        find_pregrasp(setup.robot, setup.scene, setup.checker, side, np.random.default_rng(0),
                      np.asarray(cfg.robot.start))
    assert e.value.key == "scene.object" and "grasp.approach: top" in str(e.value)


def test_criterion_moves_a_holding_candidate_first(wide):
    """Without the criterion the candidates are in score order; with it the first is one whose
    closed grasp holds (checked here again, independently of the order)."""
    cfg, setup = wide
    q0 = np.asarray(cfg.robot.start)
    plain = find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp, np.random.default_rng(0), q0)
    assert [c.score for c in plain] == sorted(c.score for c in plain)
    assert all(c.grasp_ok is None for c in plain)
    checked = find_pregrasp(setup.robot, setup.scene, setup.checker, cfg.grasp, np.random.default_rng(0), q0,
                            cfg.grasp_quality)
    assert checked[0].grasp_ok is True
    assert sorted(c.score for c in checked) == sorted(c.score for c in plain)
    rest = [c for c in checked[1:]]
    assert [c.score for c in rest] == sorted(c.score for c in rest)      # the others keep their order
    assert all(c.grasp_ok is False for c in checked if c.score < checked[0].score)


def test_wide_box_plans_and_grasps_from_above(tmp_path, wide):
    """`plan` on the shipped config: exact, the palm ends over the box, every finger touches and
    the grasp criterion holds on the true pose."""
    cfg, setup = wide
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "ompl_infograsp", "plan", str(WIDE), "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    r = json.loads((out / "result.json").read_text())
    assert r["status"] == "exact"
    closure = r["grasp"]["closure"]
    assert sum(closure["contact"]) >= 3 and closure["max_penetration"] <= cfg.grasp.max_penetration
    robot = setup.robot
    q = np.asarray(closure["q"])
    palm = robot.frame_placement(q, robot.palm_frame)
    assert palm.rotation[2, 2] < -0.999                                          # normal down
    assert np.linalg.norm(palm.translation[:2] - setup.scene.object_pose.translation[:2]) < 1e-3
    v = judge_robot_grasp(robot, robot.sensor_positions(q), setup.scene.object_pose.rotation,
                          setup.scene.object_pose.translation, setup.scene.object_shape, cfg.grasp_quality)
    assert v.success, v.reason


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.5, 0.3, 0.2), (1.4, -0.7, 2.0)])
def test_top_height_against_dense_surface_samples(rpy):
    """``top_height`` of each primitive at a tilt against the highest of many surface points."""
    from ompl_infograsp.model.shapes import Capsule, support, top_height

    R = pin.rpy.rpyToMatrix(*rpy)
    t = np.array([0.1, -0.2, 0.3])
    th = np.linspace(0.0, 2 * math.pi, 20001)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(200000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    ring = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    pts = {
        "cylinder": np.vstack([0.04 * ring + [0, 0, 0.1], 0.04 * ring - [0, 0, 0.1]]),
        "box": np.array([[sx, sy, sz] for sx in (-0.035, 0.035) for sy in (-0.11, 0.11) for sz in (-0.03, 0.03)]),
        "capsule": np.vstack([0.03 * u + [0, 0, 0.05], 0.03 * u - [0, 0, 0.05]]),
        "sphere": 0.05 * u,
    }
    shapes = {"cylinder": Cylinder(0.04, 0.2), "box": Box((0.07, 0.22, 0.06)),
              "capsule": Capsule(0.03, 0.1), "sphere": Sphere(0.05)}
    dirs = np.vstack([[0.0, 0.0, 1.0], rng.normal(size=(5, 3))])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    for name, shape in shapes.items():
        sampled = float(np.max(pts[name] @ R[2]) + t[2])
        assert top_height(shape, R, t) == pytest.approx(sampled, abs=2e-5), name
        for d in dirs:                                   # the support function along any direction
            world = pts[name] @ R.T + t
            assert support(shape, R, t, d) == pytest.approx(float(np.max(world @ d)), abs=2e-5), name


def test_a_lying_bottle_is_grasped_across(robot):
    """A cylinder lying along world y (roll 90 deg): the top grasp closes across it (along x,
    the 8 cm width, not the 20 cm length), and the palm stands off its top (z = r + r + s)."""
    pose = pin.SE3(pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0), np.array([0.5, 0.0, 0.04]))
    cyl = Cylinder(0.04, 0.2)
    yaw = top_closing_yaw(robot, pose, cyl)
    assert abs(math.cos(yaw)) == pytest.approx(1.0, abs=1e-9) and math.cos(yaw) > 0   # away from the base
    d, w = narrowest_horizontal(cyl, pose.rotation, pose.translation)
    assert w == pytest.approx(0.08, abs=1e-9) and abs(d[0]) == pytest.approx(1.0, abs=1e-9)
    T = top_pregrasp_pose(pose, cyl, yaw, 0.05)
    assert np.allclose(T.translation, [0.5, 0.0, 0.04 + 0.04 + 0.05], atol=2e-5)


def test_a_gripper_grasps_from_above(tmp_path):
    """The Panda's jaws (palm x = the jaw axis) close from above across a 5 cm wide box: the
    first candidate holds (both pads on the long sides, squeeze inside the friction cones)."""
    text = WIDE.read_text().replace("description: ur5_fivefinger", "description: panda")
    text = "\n".join("  start: null" if line.startswith("  start:") else line for line in text.splitlines())
    text = text.replace("size: [0.07, 0.22, 0.06]", "size: [0.05, 0.22, 0.06]")
    text = text.replace("grasp_standoff: 0.02", "grasp_standoff: 0.007")
    path = tmp_path / "panda_top.yaml"
    path.write_text(text)
    cfg = load_config(path)
    setup = build_setup(cfg)
    robot = setup.robot
    assert len(robot.arm_idx_q) == 7                                              # the Panda
    cands = find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, np.random.default_rng(0),
                          robot.q_start[robot.arm_idx_q], cfg.grasp_quality)
    assert cands[0].grasp_ok is True
    palm_x = cands[0].target.rotation[:, 0]
    assert abs(float(palm_x @ setup.scene.object_pose.rotation[:, 0])) > 0.999     # across the 5 cm side


def _written_three_ways(tmp_path, pose: pin.SE3):
    """The wide box (7 x 22 x 6 cm in the world) at ``pose``, written as a user might: upright,
    as Box(0.07, 0.06, 0.22) rolled 90 deg about x, and as a y-up OBJ of it (pybullet's meshes
    are y-up) stood up with the object's rpy. (label, shape, world pose) each."""
    roll = pin.SE3(pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0), np.zeros(3))
    v, f = gen.box((0.07, 0.06, 0.22))
    gen.write_obj(tmp_path / "box_y_up.obj", [(v, f)], "the wide box, y up")
    return [("upright", Box((0.07, 0.22, 0.06)), pose),
            ("rolled box", Box((0.07, 0.06, 0.22)), pose * roll),
            ("y-up mesh", load_mesh(str(tmp_path / "box_y_up.obj")), pose * roll)]


def test_the_verdict_does_not_depend_on_how_the_object_frame_is_written(tmp_path, wide):
    """The wide box's closed top grasp, judged on the same box written three ways
    (:func:`_written_three_ways`): the same hand round the same solid gets the same verdict and
    the same lateral contacts. The lateral test used to be about the object frame's z, which the
    roll lays horizontal: the four side contacts were judged caps, the palm on the top lateral,
    and the grasp failed (as pybullet's duck did, stood up with ``scene.object.rpy``)."""
    cfg, setup = wide
    robot = setup.robot
    cands = find_pregrasp(robot, setup.scene, setup.checker, cfg.grasp, np.random.default_rng(0),
                          np.asarray(cfg.robot.start), cfg.grasp_quality)
    approach = reach_in(robot, cands[0].q_arm, cfg.grasp.reach_in_distance, cfg.grasp)
    q = close_fingers(robot, setup.scene.object_pose, setup.scene.object_shape, approach[-1], cfg.grasp).q
    verdicts = {}
    for label, shape, pose in _written_three_ways(tmp_path, setup.scene.object_pose):
        verdicts[label] = judge_robot_grasp(robot, robot.sensor_positions(q), pose.rotation, pose.translation,
                                            shape, cfg.grasp_quality)
    assert verdicts["upright"].success, verdicts["upright"].reason
    for label, v in verdicts.items():
        assert v.success, (label, v.reason)
        assert v.lateral_contacts == verdicts["upright"].lateral_contacts, label
        assert v.opposition_angle == pytest.approx(verdicts["upright"].opposition_angle, abs=1e-6), label


def test_gripper_and_side_grasp_do_not_depend_on_the_frame_either(tmp_path):
    """Two pads squeezing the wide box on its long sides' ends (its 22 cm faces, normal to
    world y, which the roll turns the object frame's z along) pass however the box is written;
    and the side pre-grasp of each writing is the same palm pose (palm y down the world
    vertical), not one rolled 90 deg about the approach."""
    pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3), np.array([0.5, 0.1, 0.03]))
    y = pose.rotation[:, 1]
    pads = np.array([pose.translation - (0.11 + 0.009) * y, pose.translation + (0.11 + 0.009) * y,
                     pose.translation + [0.0, 0.0, 0.2]])
    criterion = GripperCriterion(("left_pad", "right_pad"))
    poses = []
    for label, shape, p in _written_three_ways(tmp_path, pose):
        v = judge_gripper_grasp(pads, ("left_pad", "right_pad", "palm_center"), np.array([0.009, 0.009, 0.015]),
                                p.rotation, p.translation, shape, criterion)
        assert v.success and v.lateral_contacts == ("left_pad", "right_pad"), (label, v.reason)
        poses.append((label, pregrasp_pose(p, shape, 0.7854, 0.05)))
    for label, T in poses:
        assert np.allclose(T.rotation[:, 1], [0.0, 0.0, -1.0], atol=1e-9), label
        assert np.allclose(T.homogeneous, poses[0][1].homogeneous, atol=1e-4), label
