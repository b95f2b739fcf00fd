# Robot description: UR5 (example-robot-data) + 15-DOF five-finger hand mounted on tool0.
# Everything robot-specific is read from here by ompl_infograsp.robot.load_robot("ur5_fivefinger").
# Relative paths are relative to this file; package:// is example-robot-data's share folder.
name: ur5_fivefinger
arm:
  urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  srdf: package://example-robot-data/robots/ur_description/srdf/ur5.srdf
  collision: ur5_collision.yaml            # primitives; the URDF's STL meshes are not used
hand:
  urdf: fivefinger_hand/hand.urdf
  collision: fivefinger_hand/hand_collision.yaml
mount:
  frame: tool0                             # arm frame the hand root (hand_base) is attached to
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]                     # fingers along tool0 +z, palm normal along tool0 +x
srdf: ur5_fivefinger.srdf                  # disabled self-collision pairs of the combined robot
# Open hand: fingers straight (their fixed fan spreads them); thumb straight, abducted sideways in
# the palm plane (CMC thumb_joint1 = 0: not yet opposed, out of the way during the reach). By joint name.
hand_open:
  thumb_joint1: 0.0
  thumb_joint2: 0.0
  thumb_joint3: 0.0
  index_joint1: 0.0
  index_joint2: 0.0
  index_joint3: 0.0
  middle_joint1: 0.0
  middle_joint2: 0.0
  middle_joint3: 0.0
  ring_joint1: 0.0
  ring_joint2: 0.0
  ring_joint3: 0.0
  little_joint1: 0.0
  little_joint2: 0.0
  little_joint3: 0.0
# Arm start [rad] (shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3): fingertips
# 0.33 m above the table top (z = 0) and 0.13 m above the default object top, fingers pointing
# down, in front of the robot; every arm joint may move +-0.1 rad from it without collision.
start_arm: [0.0, -1.9, 1.6, -1.27, -1.5708, 0.0]
palm_frame: palm_center
sensors:
  - {name: thumb_tip, frame: thumb_tip, radius: 0.0095}
  - {name: index_tip, frame: index_tip, radius: 0.009}
  - {name: middle_tip, frame: middle_tip, radius: 0.009}
  - {name: ring_tip, frame: ring_tip, radius: 0.009}
  - {name: little_tip, frame: little_tip, radius: 0.0085}
  - {name: palm, frame: palm_center, radius: 0.02}
