"""A two-jaw gripper whose jaws are four-bar linkages (the xArm gripper's layout), written as a
URDF + description for the kinematic closing test (tests/grasp/test_linkage_closing.py) and the
MuJoCo coupling test (tests/sim/test_coupled_jaws.py). Jaws close along y (revolute about x);
each jaw an outer knuckle, a finger kept parallel by a -1 x mimic and an inner knuckle (the
linkage's passive bar, no sensor) mimicking the drive joint; every hand joint follows
left_outer_joint. The links carry inertials for MuJoCo; the kinematic closing ignores them."""

from __future__ import annotations

from pathlib import Path

from ompl_infograsp.model.robot import RobotModel

GRIPPER = """<?xml version="1.0"?>
<robot name="linkage">
  <link name="base"/>
  <joint name="j_arm" type="revolute"><parent link="base"/><child link="palm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="palm"><inertial><mass value="0.3"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.04 0.1 0.02"/></geometry></collision></link>
{side}
</robot>
"""
SIDE = """
  <joint name="{s}_outer_joint" type="revolute"><parent link="palm"/><child link="{s}_outer"/>
    <origin xyz="0 {y1} 0.02"/><axis xyz="{a} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>{mimic}</joint>
  <link name="{s}_outer"><inertial><mass value="0.02"/><inertia ixx="3e-6" iyy="3e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>
  <joint name="{s}_finger_joint" type="revolute"><parent link="{s}_outer"/><child link="{s}_finger"/>
    <origin xyz="0 0 0.04"/><axis xyz="{b} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>
    <mimic joint="left_outer_joint"/></joint>
  <link name="{s}_finger"><inertial><mass value="0.02"/><inertia ixx="4e-6" iyy="4e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.02 0.01 0.05"/></geometry></collision></link>
  <joint name="{s}_inner_joint" type="revolute"><parent link="palm"/><child link="{s}_inner"/>
    <origin xyz="0 {y2} 0.03"/><axis xyz="{a} 0 0"/><limit lower="0" upper="0.85" effort="1" velocity="1"/>
    <mimic joint="left_outer_joint"/></joint>
  <link name="{s}_inner"><inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.015"/><geometry><box size="0.01 0.006 0.03"/></geometry></collision></link>
"""
HAND = [f"{s}_{p}_joint" for s in ("left", "right") for p in ("outer", "finger", "inner")]


def linkage_gripper(tmp_path: Path) -> RobotModel:
    sides = SIDE.format(s="left", y1=0.035, y2=0.02, a=1, b=-1, mimic="") + SIDE.format(
        s="right", y1=-0.035, y2=-0.02, a=-1, b=1, mimic='\n    <mimic joint="left_outer_joint"/>')
    (tmp_path / "linkage.urdf").write_text(GRIPPER.format(side=sides))
    (tmp_path / "linkage.yaml").write_text(
        "arm: {urdf: linkage.urdf}\n"
        f"hand: {{joints: [{', '.join(HAND)}]}}\n"
        "frames:\n"
        "- {name: left_pad, parent: left_finger, xyz: [0, 0.0, 0.03]}\n"
        "- {name: right_pad, parent: right_finger, xyz: [0, 0.0, 0.03]}\n"
        "palm_frame: palm\nstart_arm: [0.0]\n"
        "hand_open: {}\n"
        "hand_closed: {" + ", ".join(f"{j}: 0.85" for j in HAND) + "}\n"
        "sensors:\n- {name: left_pad, frame: left_pad, radius: 0.005}\n- {name: right_pad, frame: right_pad, radius: 0.005}\n"
        "grasp: {criterion: gripper}\n")
    return RobotModel(tmp_path / "linkage.yaml")
