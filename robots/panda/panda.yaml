# Robot description written by `ompl-infograsp robot init` (panda).
name: panda
arm: {urdf: 'package://example-robot-data/robots/panda_description/urdf/panda.urdf', srdf: 'package://example-robot-data/robots/panda_description/srdf/panda.srdf'}
hand:
  joints: [panda_finger_joint1, panda_finger_joint2]
frames:
- name: left_pad
  parent: panda_leftfinger
  xyz: [0.0, 0.0, 0.045]
  rpy: [0.0, 0.0, 0.0]
- name: right_pad
  parent: panda_rightfinger
  xyz: [0.0, 0.0, 0.045]
  rpy: [0.0, 0.0, 0.0]
- name: palm_center
  parent: panda_hand
  xyz: [0.0, 0.0, 0.066]
  rpy: [0.0, 0.0, -1.5707963267948966]
hand_open: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
hand_closed: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}
palm_frame: palm_center
start_arm: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
sensors:
- {name: left_pad, frame: left_pad, radius: 0.009}
- {name: right_pad, frame: right_pad, radius: 0.009}
- {name: palm_center, frame: palm_center, radius: 0.007}
collision: panda_collision.yaml
srdf: panda.srdf
grasp: {criterion: gripper, jaws: [left_pad, right_pad]}   # two-jaw criterion (grasp/quality.py)
