"""Closing a gripper whose jaws are four-bar linkages (the xArm gripper's layout): the passive bar
of each jaw (an "inner knuckle", a URDF mimic of the drive joint, no sensor) moves with its jaw."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.model.scene import Cylinder

from linkage_gripper import HAND, linkage_gripper  # tests/helpers


def test_a_linkages_passive_bar_moves_with_its_jaw(tmp_path: Path) -> None:
    """The inner knuckles closed as fingers of their own: with the jaws stopped on a 4 cm
    cylinder at 0.25 rad they swung on to their limit (0.85 rad), the linkage broken. Now they
    are not fingers; each follows the drive value of the jaw on its side."""
    robot = linkage_gripper(tmp_path)
    assert robot.mimic["left_inner_joint"][0] == "left_outer_joint"
    q_of = {n: robot.joint_q_index(n) for n in robot.hand_joint_names}
    rot = pin.rpy.rpyToMatrix(0.0, math.pi / 2, 0.0)           # cylinder axis along x, between the jaws
    closure = close_fingers(robot, pin.SE3(rot, np.array([0.0, 0.0, 0.085])), Cylinder(0.02, 0.04),
                            np.zeros(1), GraspOptions())
    q = closure.q
    # the jaws' fingers touch the cylinder: 0.035 - 0.04 sin(t) - 0.005 = 0.02 at t = asin(0.25)
    for s in ("left", "right"):
        assert abs(q[q_of[f"{s}_outer_joint"]] - math.asin(0.25)) < 0.01, q
        assert q[q_of[f"{s}_inner_joint"]] == q[q_of[f"{s}_outer_joint"]], (s, q)
        assert q[q_of[f"{s}_finger_joint"]] == q[q_of[f"{s}_outer_joint"]]
    assert len(closure.fingers) == 2 and closure.max_penetration == 0.0
    assert all(d < 2e-3 for d in closure.tip_distances), closure.tip_distances
