# Robot description written by `ompl-infograsp robot init` (ur5_allegro).
name: ur5_allegro
arm: {urdf: 'package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf', srdf: 'package://example-robot-data/robots/ur_description/srdf/ur5.srdf'}
hand: {urdf: 'package://example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf'}
mount:
  frame: tool0
  xyz: [0.0, 0.0, 0.095]
  rpy: [0.0, 0.0, 0.0]
frames:
- name: palm_center
  parent: palm_link
  xyz: [0.0111, 0.03, -0.03]
  rpy: [-1.570796, -1.48353, -1.570796]
hand_open: {joint_12.0: 0.263}
hand_closed: {joint_0.0: 0.0, joint_4.0: 0.0, joint_8.0: 0.0}
palm_frame: palm_center
start_arm: [-1.0779, -2.2587, 2.524, -0.2653, 1.2782, 0.0]
sensors:
- {name: link_3.0_tip, frame: link_3.0_tip, radius: 0.012}
- {name: link_15.0_tip, frame: link_15.0_tip, radius: 0.012}
- {name: link_7.0_tip, frame: link_7.0_tip, radius: 0.012}
- {name: link_11.0_tip, frame: link_11.0_tip, radius: 0.012}
- {name: palm_center, frame: palm_center, radius: 0.02}
collision: ur5_allegro_collision.yaml
srdf: ur5_allegro.srdf
