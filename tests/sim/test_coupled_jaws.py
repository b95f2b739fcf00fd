"""URDF mimic couplings in MuJoCo (sim/mjcf.py joint equalities, sim/execute.py servos): a coupled
gripper closes as one mechanism. Its followers' servos aim where the coupling puts them, its
guarded closing stops once every jaw of the mechanism feels the object, and a four-bar linkage's
coupling (the xArm gripper's layout, written below) holds under load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from ompl_infograsp.grasp.quality import tactile_grasp_check  # noqa: E402
from ompl_infograsp.model.scene import Box, Cylinder, Scene  # noqa: E402
from ompl_infograsp.sim.execute import MujocoExecutor  # noqa: E402

from linkage_gripper import HAND, linkage_gripper  # noqa: E402  (tests/helpers)


def far_scene() -> Scene:
    """A table and a cylinder out of the gripper's reach (the tests load the gripper directly)."""
    return Scene(Box((0.2, 0.2, 0.02)), pin.SE3(np.eye(3), np.array([1.0, 0.0, -0.5])), Cylinder(0.02, 0.05),
                 pin.SE3(np.eye(3), np.array([1.0, 0.0, -0.465])))


def test_a_followers_servo_aims_where_its_leader_puts_it(tmp_path: Path) -> None:
    """The kinematic closing moves each jaw on its own; a follower servo given its own target
    (here 0.1 rad while the leader aims at 0.5) fought the joint equality. Now every follower's
    target is the coupling's, so the mechanism settles on the leader's target, linkage intact."""
    robot = linkage_gripper(tmp_path)
    ex = MujocoExecutor(robot, far_scene(), self_collision=False)   # no SRDF: adjacent links would collide
    q = robot.full_q(np.zeros(1))
    ex.reset(q)
    q[robot.joint_q_index("left_outer_joint")] = 0.5
    for j in HAND[1:]:
        q[robot.joint_q_index(j)] = 0.1              # what an unequal kinematic closing asks
    ex._set_ctrl(q)
    ex._step(ex._steps(1.0))
    got = ex.q()
    for j in HAND:
        assert got[robot.joint_q_index(j)] == pytest.approx(0.5, abs=0.01), (j, got[robot.hand_idx_q])


def test_a_loaded_linkage_keeps_its_coupling(tmp_path: Path) -> None:
    """With MuJoCo's default equality stiffness the coupling of light links gave way under the
    servos' load: the pybullet xArm's jaws held a cylinder with the fingers 0.03 rad off their
    mimic angle (1.5 mm at the pad) and closed 0.07 rad past the kinematic closing. Now the
    equalities are stiff (solref at two time steps): a 0.3 N m load on each follower, against
    the drive's servo, bends this linkage by 4e-5 rad (1e-3 with MuJoCo's defaults)."""
    robot = linkage_gripper(tmp_path)
    ex = MujocoExecutor(robot, far_scene(), self_collision=False)   # no SRDF: adjacent links would collide
    q = robot.full_q(np.zeros(1))
    q[[robot.joint_q_index(j) for j in HAND]] = 0.4
    ex.reset(q)
    m, d = ex.model, ex.data
    for j in HAND[1:]:
        d.qfrc_applied[ex.dofadr[robot.joint_q_index(j)]] = -0.3
    ex._step(ex._steps(1.0))
    got = ex.q()
    lead = got[robot.joint_q_index("left_outer_joint")]
    bend = max(abs(got[robot.joint_q_index(j)] - lead) for j in HAND[1:])
    assert bend < 2e-4, got[robot.hand_idx_q]


@pytest.mark.parametrize("dx", [-0.01, 0.03])
def test_the_pandas_coupled_jaws_close_as_one(dx):
    """The shipped Panda, the true cylinder 1 cm / 3 cm along x off p^1: one jaw touches first
    and the kinematic closing moves the jaws unequally ([0.04, 0.026], [0, 0.04]). Before, the
    first jaw to feel the object froze while its mimic twin kept closing: at 3 cm the two servos
    fought across the equality and the jaws stalled 10 mm apart from their coupling, half closed.
    Now the pair stops only once both pads feel the object, and stays coupled: at 1 cm it
    centres the cylinder and lifts it, at 3 cm it closes fully (the cylinder is not between the
    jaws: an honest miss)."""
    from test_execute import Scenario   # tests/sim/test_execute.py (same folder)

    s = Scenario("configs/panda_x_uncertainty.yaml")
    robot = s.robot
    ex, closure = s.closed_off_the_most_likely_pose(dx)
    jaws_kin = closure.q[robot.hand_idx_q]
    assert abs(jaws_kin[0] - jaws_kin[1]) > 0.01          # the kinematic closing: unequal jaws
    grasp = ex.close_and_lift(closure.q[robot.hand_idx_q], s.cfg.grasp,
                              lift_if=lambda t: tactile_grasp_check(robot, t, s.cfg.grasp_quality))
    jaws = grasp.q_closed[robot.hand_idx_q]
    assert abs(jaws[0] - jaws[1]) < 1e-3, jaws
    if dx == -0.01:
        assert grasp.success, grasp.reason
    else:
        assert jaws.max() < 0.005, jaws                  # closed, not stalled half way
