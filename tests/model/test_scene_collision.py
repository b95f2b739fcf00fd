"""Scene validation, the collision checker and the OMPL SpaceInformation."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_infograsp.model.collision import CollisionChecker
from ompl_infograsp.errors import ConfigError
from ompl_infograsp.model.robot import load_robot
from ompl_infograsp.model.scene import Box, Cylinder, Scene, Sphere, default_scene
from ompl_infograsp.planning.space import arm_state, make_space_information, state_to_array


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5_fivefinger")


@pytest.fixture(scope="module")
def checker(robot):
    return CollisionChecker(robot, default_scene())


def _ik(robot, target: pin.SE3, q0: np.ndarray, frame: str = "palm_center") -> np.ndarray:
    """Damped least squares on the arm joints; returns q (21,) with arm joints wrapped to [-pi, pi]."""
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id(frame)
    q = q0.copy()
    for _ in range(300):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[fid].inverse() * target).vector
        if np.linalg.norm(err) < 1e-10:
            break
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, robot.arm_idx_q]
        q[robot.arm_idx_q] += jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), err)
    assert np.linalg.norm(err) < 1e-6, "IK did not converge"
    q[robot.arm_idx_q] = (q[robot.arm_idx_q] + math.pi) % (2 * math.pi) - math.pi
    return q


# palm normal (palm_center z) = world +x towards the cylinder, fingers (palm_center x) = world +y
SIDE = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
SIDE_SEED = np.array([-0.3, -1.3, 2.0, -0.7, -0.3, 3.0])


# ----------------------------------------------------------------------------- scene
def test_scene_validation_names_the_field():
    with pytest.raises(ConfigError, match="radius"):
        Cylinder(-0.04, 0.2)
    with pytest.raises(ConfigError, match="height"):
        Cylinder(0.04, float("nan"))
    with pytest.raises(ConfigError, match=r"size\[2\]"):
        Box((1.0, 1.0, 0.0))
    with pytest.raises(ConfigError, match="radius"):
        Sphere(float("inf"))
    bad = pin.SE3(np.eye(3), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ConfigError, match="object_pose"):
        Scene(Box((1, 1, 1)), pin.SE3.Identity(), Cylinder(0.04, 0.2), bad)


def test_default_scene():
    s = default_scene()
    assert s.table_top_z == pytest.approx(0.0)
    assert s.table_shape.size == (1.0, 1.2, 0.05)
    assert s.object_shape == Cylinder(0.04, 0.2)
    assert np.allclose(s.object_pose.translation, [0.5, 0.1, 0.1])
    # table is in front of the robot, not under its base (x from 0.2 to 1.2)
    assert s.table_pose.translation[0] - s.table_shape.size[0] / 2 > 0.1
    assert s.table_shape.to_coal().halfSide[2] == pytest.approx(0.025)


# ----------------------------------------------------------------------------- checker
def test_start_is_valid(robot, checker):
    assert checker.is_valid(robot.q_start)
    assert checker.is_valid_arm(robot.q_start[robot.arm_idx_q])
    tips = robot.sensor_positions(robot.q_start)
    assert tips[:, 2].min() > 0.3             # hand well above the table top (z = 0)
    rng = np.random.default_rng(2)                # and not touching anything: free to move
    q_arm = robot.q_start[robot.arm_idx_q]
    assert all(checker.is_valid_arm(q_arm + d) for d in rng.uniform(-0.1, 0.1, (100, 6)))


def test_pregrasp_near_object_is_valid_and_inside_is_not(robot, checker):
    s = default_scene()
    axis = s.object_pose.translation
    r = s.object_shape.radius
    pre = pin.SE3(SIDE, axis + np.array([-(r + 0.03), 0.0, 0.05]))     # palm 3 cm from the surface
    q = _ik(robot, pre, robot.full_q(SIDE_SEED))
    assert checker.is_valid(q), checker.colliding_pairs(q)
    assert checker.is_valid_arm(q[robot.arm_idx_q])
    palm = robot.frame_placement(q, "palm_center").translation
    assert np.linalg.norm((palm - axis)[:2]) - r == pytest.approx(0.03, abs=1e-6)
    # the same hand pose with the palm on the cylinder axis: hand inside the object
    inside = _ik(robot, pin.SE3(SIDE, axis + np.array([0.0, 0.0, 0.05])), q)
    assert not checker.is_valid(inside)
    assert not checker.is_valid_arm(inside[robot.arm_idx_q])
    assert any("object" in pair for pair in checker.colliding_pairs(inside))
    # without the object the arm is free there (it is the object, not the table, that collides)
    free = CollisionChecker(robot, s, include_object=False)
    assert free.is_valid(q)


def test_hand_in_table_is_invalid(robot, checker):
    down = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    q = _ik(robot, pin.SE3(down, np.array([0.5, -0.3, 0.03])), robot.q_start)
    assert robot.sensor_positions(q)[:5, 2].min() < 0.0          # fingertips below the top
    assert not checker.is_valid(q)
    assert not checker.is_valid_arm(q[robot.arm_idx_q])
    assert any("table" in pair for pair in checker.colliding_pairs(q))
    # raise the same hand 0.2 m: valid again
    q_up = _ik(robot, pin.SE3(down, np.array([0.5, -0.3, 0.25])), q)
    assert checker.is_valid(q_up), checker.colliding_pairs(q_up)


def test_arm_folded_onto_itself_is_invalid(robot, checker):
    q = robot.full_q(np.array([0.0, -1.57, 3.0, 0.0, 0.0, 0.0]))   # elbow folded back
    assert not checker.is_valid(q)
    assert not checker.is_valid_arm(q[robot.arm_idx_q])
    pairs = checker.colliding_pairs(q)
    assert pairs and all("table" not in p and "object" not in p for p in pairs)
    q2 = robot.full_q(np.array([0.0, -1.57, 2.8, 2.0, 1.0, 0.0]))  # hand folded onto the upper arm
    assert any(a.startswith("upper_arm") and b.startswith(("palm", "thumb", "index", "wrist_3"))
               for a, b in checker.colliding_pairs(q2))
    assert not checker.is_valid_arm(q2[robot.arm_idx_q])


def test_joint_limits_and_closed_hand_self_collision(robot, checker):
    q = robot.q_start.copy()
    q[robot.hand_idx_q[0]] = 1.7                 # beyond the 1.6 rad flexion limit
    assert not checker.is_valid(q)
    q_arm = robot.q_start[robot.arm_idx_q].copy()
    q_arm[2] = 3.2                               # elbow beyond +-pi
    assert not checker.is_valid_arm(q_arm)
    # fully curled fingers and thumb: the thumb runs into the fingers/palm
    closed = robot.full_q(robot.q_start[robot.arm_idx_q], np.full(15, 1.6))
    assert not checker.is_valid(closed)


def test_arm_query_equals_full_query(robot, checker):
    """The rigid, merged open-hand model answers exactly as the full 21-DOF model."""
    rng = np.random.default_rng(11)
    qs = rng.uniform(-math.pi, math.pi, size=(3000, 6))
    fast = np.array([checker.is_valid_arm(q) for q in qs])
    full = np.array([checker.is_valid(robot.full_q(q)) for q in qs])
    assert 0.2 < fast.mean() < 0.9               # both outcomes are exercised
    assert np.array_equal(fast, full)
    assert checker.n_pairs_arm < checker.n_pairs


# ----------------------------------------------------------------------------- space
def test_space_information(robot, checker):
    arm = make_space_information(robot, checker)
    si = arm.si
    space = si.getStateSpace()
    assert space.getDimension() == 6
    b = space.getBounds()
    assert b.low[2] == pytest.approx(-math.pi) and b.high[0] == pytest.approx(math.pi)
    s = arm_state(si, robot.q_start[robot.arm_idx_q])
    assert np.array_equal(state_to_array(s), robot.q_start[robot.arm_idx_q])
    assert si.isValid(s)
    folded = arm_state(si, [0.0, -1.57, 3.0, 0.0, 0.0, 0.0])
    assert not si.isValid(folded)
    assert not si.checkMotion(s, folded)
    near = arm_state(si, robot.q_start[robot.arm_idx_q] + 0.05)
    assert si.checkMotion(s, near)
    assert arm.validity.calls > 0 and arm.dimension == 6 and arm.motion_validator is None
    with pytest.raises(ConfigError, match="resolution"):
        make_space_information(robot, checker, resolution=0.0)


def test_compiled_limit_test_equals_numpy():
    """``kernels.outside_limits`` (the checker's joint-limit test) against numpy's comparisons,
    on the boundaries too (a value equal to a limit is inside)."""
    from ompl_infograsp.kernels import outside_limits

    rng = np.random.default_rng(5)
    lo, hi = -rng.uniform(0.5, 3.0, 7), rng.uniform(0.5, 3.0, 7)
    qs = rng.uniform(-3.5, 3.5, (4000, 7))
    qs[:50] = np.where(rng.random((50, 7)) < 0.5, lo, hi)       # exactly on a limit
    got = np.array([outside_limits(q, lo, hi) for q in qs])
    assert np.array_equal(got, (qs < lo).any(axis=1) | (qs > hi).any(axis=1))
    assert got.any() and not got.all() and not got[:50].any()
