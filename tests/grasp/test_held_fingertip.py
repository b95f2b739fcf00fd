"""Closing a gripper whose fingertips hang behind a held joint (pybullet's KUKA gripper: each tip
is a revolute ``*_base_tip_joint`` that is no hand joint, held at its value): the tip's geometry
and its pad move with the jaw, so they stop the jaw."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ompl_infograsp.grasp.closing import _finger_groups, close_fingers
from ompl_infograsp.grasp.options import GraspOptions
from ompl_infograsp.grasp.quality import judge_robot_grasp
from ompl_infograsp.model.robot import RobotModel
from ompl_infograsp.model.scene import Cylinder

# prismatic jaws closing along y; above each jaw (which stays below the object) a tip on a
# revolute joint that the description does not list as a hand joint (held at 0)
GRIPPER = """<?xml version="1.0"?>
<robot name="tipped">
  <link name="base"/>
  <joint name="j_arm" type="revolute"><parent link="base"/><child link="palm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="palm"><collision><geometry><box size="0.04 0.12 0.02"/></geometry></collision></link>
{side}
</robot>
"""
SIDE = """
  <joint name="{s}_jaw_joint" type="prismatic"><parent link="palm"/><child link="{s}_jaw"/>
    <origin xyz="0 {y} 0.01"/><axis xyz="0 {a} 0"/><limit lower="0" upper="0.05" effort="1" velocity="1"/></joint>
  <link name="{s}_jaw"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>
  <joint name="{s}_tip_joint" type="revolute"><parent link="{s}_jaw"/><child link="{s}_tip"/>
    <origin xyz="0 0 0.04"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="{s}_tip"><collision><origin xyz="0 {t} 0.02"/><geometry><box size="0.02 0.008 0.04"/></geometry></collision></link>
"""


def tipped_gripper(tmp_path: Path) -> RobotModel:
    sides = (SIDE.format(s="left", y=0.05, a=-1, t=-0.003) + SIDE.format(s="right", y=-0.05, a=1, t=0.003))
    (tmp_path / "tipped.urdf").write_text(GRIPPER.format(side=sides))
    (tmp_path / "tipped.yaml").write_text(
        "arm: {urdf: tipped.urdf, joints: [j_arm]}\n"
        "hand: {joints: [left_jaw_joint, right_jaw_joint]}\n"
        "frames:\n"
        "- {name: left_pad, parent: left_tip, xyz: [0, -0.007, 0.02]}\n"
        "- {name: right_pad, parent: right_tip, xyz: [0, 0.007, 0.02]}\n"
        "palm_frame: palm\nstart_arm: [0.0]\n"
        "hand_open: {left_jaw_joint: 0.0, right_jaw_joint: 0.0}\n"
        "hand_closed: {left_jaw_joint: 0.05, right_jaw_joint: 0.05}\n"
        "sensors:\n- {name: left_pad, frame: left_pad, radius: 0.004}\n- {name: right_pad, frame: right_pad, radius: 0.004}\n"
        "grasp: {criterion: gripper}\n")
    return RobotModel(tmp_path / "tipped.yaml")


def test_a_fingertip_behind_a_held_joint_stops_its_jaw(tmp_path: Path) -> None:
    """Before, a finger's links and tip sensor were those on its own hand joints only: the tips
    (on the held joints) were never checked, the jaws closed to their limit through the cylinder
    (19 mm deep) and the pads sank in (pybullet's KUKA gripper in MuJoCo trials: the criterion
    failed on every closing with "penetration 7 mm by left_pad", MuJoCo lifted). Now each tip
    belongs to its jaw: the jaws stop with the pads on the cylinder, nothing penetrates."""
    robot = tipped_gripper(tmp_path)
    assert set(robot.held_joint_names) == {"left_tip_joint", "right_tip_joint"}
    groups = _finger_groups(robot)
    assert [robot.sensors[g[3]].name for g in groups] == ["left_pad", "right_pad"]
    rot = pin.rpy.rpyToMatrix(0.0, math.pi / 2, 0.0)           # axis along x, between the tips
    pose = pin.SE3(rot, np.array([0.0, 0.0, 0.07]))
    cylinder = Cylinder(0.015, 0.04)
    closure = close_fingers(robot, pose, cylinder, np.zeros(1), GraspOptions())
    q = closure.q[robot.hand_idx_q]
    # the pad (radius 4 mm, centred on the tip's inner face) reaches r = 0.015 at 0.05 - 0.007 - 0.019
    np.testing.assert_allclose(q, [0.024, 0.024], atol=1.5e-3)
    assert closure.max_penetration == 0.0
    assert all(closure.contact), closure.tip_distances
    verdict = judge_robot_grasp(robot, robot.sensor_positions(closure.q), rot, pose.translation, cylinder)
    assert verdict.success, verdict.reason
