"""Closing a gripper whose jaws are four-bar linkages (the xArm gripper's layout): the passive bar
of each jaw (an "inner knuckle", a URDF mimic of the drive joint, no sensor) moves with its jaw."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ompl_infograsp.grasp.closing import close_fingers
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.model.robot import RobotModel
from ompl_infograsp.model.scene import Cylinder

# jaws close along y (revolute about x); each jaw: outer knuckle (drive / its mirror), a finger kept
# parallel by a -1 x mimic, and a short inner knuckle that only mimics the drive joint
GRIPPER = """<?xml version="1.0"?>
<robot name="linkage">
  <link name="base"/>
  <joint name="j_arm" type="revolute"><parent link="base"/><child link="palm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="palm"><collision><geometry><box size="0.04 0.1 0.02"/></geometry></collision></link>
{side}
</robot>
"""
SIDE = """
  <joint name="{s}_outer_joint" type="revolute"><parent link="palm"/><child link="{s}_outer"/>
    <origin xyz="0 {y1} 0.02"/><axis xyz="{a} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>{mimic}</joint>
  <link name="{s}_outer"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>
  <joint name="{s}_finger_joint" type="revolute"><parent link="{s}_outer"/><child link="{s}_finger"/>
    <origin xyz="0 0 0.04"/><axis xyz="{b} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>
    <mimic joint="left_outer_joint"/></joint>
  <link name="{s}_finger"><collision><origin xyz="0 0 0.025"/><geometry><box size="0.02 0.01 0.05"/></geometry></collision></link>
  <joint name="{s}_inner_joint" type="revolute"><parent link="palm"/><child link="{s}_inner"/>
    <origin xyz="0 {y2} 0.03"/><axis xyz="{a} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>
    <mimic joint="left_outer_joint"/></joint>
  <link name="{s}_inner"><collision><origin xyz="0 0 0.015"/><geometry><box size="0.01 0.006 0.03"/></geometry></collision></link>
"""


def linkage_gripper(tmp_path: Path) -> RobotModel:
    sides = SIDE.format(s="left", y1=0.035, y2=0.02, a=1, b=-1, mimic="") + SIDE.format(
        s="right", y1=-0.035, y2=-0.02, a=-1, b=1, mimic='\n    <mimic joint="left_outer_joint"/>')
    (tmp_path / "linkage.urdf").write_text(GRIPPER.format(side=sides))
    hand = [f"{s}_{p}_joint" for s in ("left", "right") for p in ("outer", "finger", "inner")]
    (tmp_path / "linkage.yaml").write_text(
        "arm: {urdf: linkage.urdf}\n"
        f"hand: {{joints: [{', '.join(hand)}]}}\n"
        "frames:\n"
        "- {name: left_pad, parent: left_finger, xyz: [0, 0.0, 0.03]}\n"
        "- {name: right_pad, parent: right_finger, xyz: [0, 0.0, 0.03]}\n"
        "palm_frame: palm\nstart_arm: [0.0]\n"
        "hand_open: {}\n"
        "hand_closed: {" + ", ".join(f"{j}: 0.85" for j in hand) + "}\n"
        "sensors:\n- {name: left_pad, frame: left_pad, radius: 0.005}\n- {name: right_pad, frame: right_pad, radius: 0.005}\n"
        "grasp: {criterion: gripper}\n")
    return RobotModel(tmp_path / "linkage.yaml")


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
