# Fitted by `ompl-infograsp robot init`: one primitive per URDF collision geometry, enclosing every mesh vertex (+0.5 mm); URDF primitives kept as given.
description: panda collision primitives
geometries:
- link: panda_link0
  shape: box
  size: [0.226646, 0.190284, 0.141035]
  xyz: [-0.0412559, 2.83e-05, 0.0699852]
  rpy: [0.0, -0.0, 0.0]
- link: panda_link1
  shape: box
  size: [0.111148, 0.185565, 0.247977]
  xyz: [8.71e-05, -0.0370904, -0.0685155]
  rpy: [0.0, -0.0, 0.0]
- link: panda_link2
  shape: box
  size: [0.111138, 0.25023, 0.185586]
  xyz: [-8.43e-05, -0.0693948, 0.0371964]
  rpy: [0.0, -0.0, 0.0]
- link: panda_link3
  shape: capsule
  radius: 0.088002
  length: 0.103126
  xyz: [0.0493344, 0.0248195, -0.0419153]
  rpy: [-2.1789224, 0.4542898, 1.9355067]
- link: panda_link4
  shape: box
  size: [0.25617, 0.157514, 0.135832]
  xyz: [-0.0386053, 0.0472819, 0.0207926]
  rpy: [-1.4622563, 0.5424958, 2.4832807]
- link: panda_link5
  shape: box
  size: [0.3475, 0.167979, 0.111074]
  xyz: [0.0026651, 0.0348293, -0.1097107]
  rpy: [-1.6319022, 1.1348416, -1.5942256]
- link: panda_link6
  shape: box
  size: [0.181213, 0.134069, 0.101294]
  xyz: [0.0421013, 0.0151462, 0.0061618]
  rpy: [0.0, -0.0, 0.0]
- link: panda_link7
  shape: box
  size: [0.142869, 0.090061, 0.059141]
  xyz: [0.0120027, 0.0124632, 0.0797171]
  rpy: [3.1121553, -0.0348566, 0.796377]
- link: panda_hand
  shape: box
  size: [0.064252, 0.205416, 0.092887]
  xyz: [-1.01e-05, -0.0017819, 0.0200187]
  rpy: [0.0, -0.0, 0.0]
- link: panda_leftfinger
  shape: box
  size: [0.022, 0.015, 0.02]
  xyz: [0.0, 0.0185, 0.011]
  rpy: [0.0, -0.0, 0.0]
- link: panda_leftfinger
  shape: box
  size: [0.022, 0.0088, 0.0038]
  xyz: [0.0, 0.0068, 0.0022]
  rpy: [0.0, -0.0, 0.0]
- link: panda_leftfinger
  shape: box
  size: [0.0175, 0.007, 0.0235]
  xyz: [0.0, 0.0159, 0.02835]
  rpy: [0.5235988, -0.0, 0.0]
- link: panda_leftfinger
  shape: box
  size: [0.0175, 0.0152, 0.0185]
  xyz: [0.0, 0.00758, 0.04525]
  rpy: [0.0, -0.0, 0.0]
- link: panda_rightfinger
  shape: box
  size: [0.022, 0.015, 0.02]
  xyz: [0.0, -0.0185, 0.011]
  rpy: [0.0, -0.0, 0.0]
- link: panda_rightfinger
  shape: box
  size: [0.022, 0.0088, 0.0038]
  xyz: [0.0, -0.0068, 0.0022]
  rpy: [0.0, -0.0, 0.0]
- link: panda_rightfinger
  shape: box
  size: [0.0175, 0.007, 0.0235]
  xyz: [0.0, -0.0159, 0.02835]
  rpy: [-0.5235988, -0.0, 0.0]
- link: panda_rightfinger
  shape: box
  size: [0.0175, 0.0152, 0.0185]
  xyz: [0.0, -0.00758, 0.04525]
  rpy: [0.0, -0.0, 0.0]
