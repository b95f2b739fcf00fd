# Fitted by `ompl-infograsp robot init`: one primitive per URDF collision geometry, enclosing every mesh vertex (+0.5 mm); URDF primitives kept as given.
description: ur5_allegro collision primitives
geometries:
- link: base_link
  shape: box
  size: [0.148213, 0.184552, 0.025003]
  xyz: [2.69e-05, -0.0182243, 0.0089989]
  rpy: [0.0, -0.0, 0.0]
- link: shoulder_link
  shape: box
  size: [0.119904, 0.131248, 0.13466]
  xyz: [4.81e-05, 0.0053775, 0.0016298]
  rpy: [0.0, -0.0, 0.0]
- link: upper_arm_link
  shape: box
  size: [0.120372, 0.134797, 0.545645]
  xyz: [-0.0002063, 0.0016987, 0.2125763]
  rpy: [0.0, -0.0, 0.0]
- link: forearm_link
  shape: box
  size: [0.117446, 0.112687, 0.490265]
  xyz: [0.0003109, -0.0013327, 0.1866469]
  rpy: [0.0, -0.0, 0.0]
- link: wrist_1_link
  shape: box
  size: [0.07849, 0.086001, 0.105676]
  xyz: [0.0001448, 0.0899998, -0.0048381]
  rpy: [0.0, -0.0, 0.0]
- link: wrist_2_link
  shape: box
  size: [0.078584, 0.105688, 0.085233]
  xyz: [-9.77e-05, -0.0048441, 0.0912662]
  rpy: [0.0, -0.0, 0.0]
- link: wrist_3_link
  shape: box
  size: [0.076031, 0.0355, 0.081516]
  xyz: [0.0, 0.0645749, 0.0027422]
  rpy: [0.0, -0.0, 0.0]
- link: ee_link
  shape: box
  size: [0.01, 0.01, 0.01]
  xyz: [-0.01, 0.0, 0.0]
  rpy: [0.0, -0.0, 0.0]
- link: palm_link
  shape: box
  size: [0.0408, 0.113, 0.095]
  xyz: [-0.0093, 0.0, -0.0475]
  rpy: [0.0, -0.0, 0.0]
- link: link_0.0
  shape: box
  size: [0.0196, 0.0275, 0.0164]
  xyz: [0.0, 0.0, 0.0082]
  rpy: [0.0, -0.0, 0.0]
- link: link_1.0
  shape: box
  size: [0.0196, 0.0275, 0.054]
  xyz: [0.0, 0.0, 0.027]
  rpy: [0.0, -0.0, 0.0]
- link: link_2.0
  shape: box
  size: [0.0196, 0.0275, 0.0384]
  xyz: [0.0, 0.0, 0.0192]
  rpy: [0.0, -0.0, 0.0]
- link: link_3.0
  shape: box
  size: [0.0196, 0.0275, 0.0267]
  xyz: [0.0, 0.0, 0.01335]
  rpy: [0.0, -0.0, 0.0]
- link: link_3.0_tip
  shape: sphere
  radius: 0.012
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, -0.0, 0.0]
- link: link_12.0
  shape: box
  size: [0.0358, 0.034, 0.0455]
  xyz: [-0.0179, 0.009, 0.0145]
  rpy: [0.0, -0.0, 0.0]
- link: link_13.0
  shape: box
  size: [0.0196, 0.0275, 0.0177]
  xyz: [0.0, 0.0, 0.00885]
  rpy: [0.0, -0.0, 0.0]
- link: link_14.0
  shape: box
  size: [0.0196, 0.0275, 0.0514]
  xyz: [0.0, 0.0, 0.0257]
  rpy: [0.0, -0.0, 0.0]
- link: link_15.0
  shape: box
  size: [0.0196, 0.0275, 0.0423]
  xyz: [0.0, 0.0, 0.02115]
  rpy: [0.0, -0.0, 0.0]
- link: link_15.0_tip
  shape: sphere
  radius: 0.012
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, -0.0, 0.0]
- link: link_4.0
  shape: box
  size: [0.0196, 0.0275, 0.0164]
  xyz: [0.0, 0.0, 0.0082]
  rpy: [0.0, -0.0, 0.0]
- link: link_5.0
  shape: box
  size: [0.0196, 0.0275, 0.054]
  xyz: [0.0, 0.0, 0.027]
  rpy: [0.0, -0.0, 0.0]
- link: link_6.0
  shape: box
  size: [0.0196, 0.0275, 0.0384]
  xyz: [0.0, 0.0, 0.0192]
  rpy: [0.0, -0.0, 0.0]
- link: link_7.0
  shape: box
  size: [0.0196, 0.0275, 0.0267]
  xyz: [0.0, 0.0, 0.01335]
  rpy: [0.0, -0.0, 0.0]
- link: link_7.0_tip
  shape: sphere
  radius: 0.012
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, -0.0, 0.0]
- link: link_8.0
  shape: box
  size: [0.0196, 0.0275, 0.0164]
  xyz: [0.0, 0.0, 0.0082]
  rpy: [0.0, -0.0, 0.0]
- link: link_9.0
  shape: box
  size: [0.0196, 0.0275, 0.054]
  xyz: [0.0, 0.0, 0.027]
  rpy: [0.0, -0.0, 0.0]
- link: link_10.0
  shape: box
  size: [0.0196, 0.0275, 0.0384]
  xyz: [0.0, 0.0, 0.0192]
  rpy: [0.0, -0.0, 0.0]
- link: link_11.0
  shape: box
  size: [0.0196, 0.0275, 0.0267]
  xyz: [0.0, 0.0, 0.01335]
  rpy: [0.0, -0.0, 0.0]
- link: link_11.0_tip
  shape: sphere
  radius: 0.012
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, -0.0, 0.0]
