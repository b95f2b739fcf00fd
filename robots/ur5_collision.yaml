# UR5 collision primitives (coal shapes), one list entry per shape, in the link's frame.
# Fitted to example-robot-data's collision STLs (meshes/ur5/collision/*.stl): each mesh's vertices
# were loaded with pinocchio/coal and capsules sized so that every vertex lies inside the union
# (worst vertex outside, per link: shoulder 2 mm, upper arm 1 mm, forearm 1 mm, wrists < 2 mm,
# wrist_3 0.7 mm); the base is a cylinder (its cable bump at y = -0.11 is left out).
# shape: capsule {radius, length (of the segment, along local z)} | cylinder {radius, length}
#        | box {size: [x, y, z]} | sphere {radius}; xyz/rpy: placement of the shape centre.
description: UR5 arm collision primitives (link frames of ur5_robot.urdf)
geometries:
- {link: base_link, shape: cylinder, radius: 0.075, length: 0.024, xyz: [0.0, 0.0, 0.009], rpy: [0.0, 0.0, 0.0]}
- {link: shoulder_link, shape: capsule, radius: 0.062, length: 0.0849, xyz: [0.0, 0.0, -0.00235], rpy: [0.0, 0.0, 0.0]}
- {link: shoulder_link, shape: capsule, radius: 0.062, length: 0.0322, xyz: [0.0, 0.0382, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: upper_arm_link, shape: capsule, radius: 0.058, length: 0.425, xyz: [0.0, 0.0, 0.2125], rpy: [0.0, 0.0, 0.0]}
- {link: upper_arm_link, shape: capsule, radius: 0.064, length: 0.0817, xyz: [0.0, 0.0005, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: upper_arm_link, shape: capsule, radius: 0.064, length: 0.0817, xyz: [0.0, 0.0005, 0.425], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: forearm_link, shape: capsule, radius: 0.042, length: 0.39225, xyz: [0.0, 0.0, 0.196125], rpy: [0.0, 0.0, 0.0]}
- {link: forearm_link, shape: capsule, radius: 0.06, length: 0.06, xyz: [0.0, 0.012, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: forearm_link, shape: capsule, radius: 0.041, length: 0.067, xyz: [0.0, -0.0007, 0.39225], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: wrist_1_link, shape: capsule, radius: 0.04, length: 0.0677, xyz: [0.0, 0.093, 0.00065], rpy: [0.0, 0.0, 0.0]}
- {link: wrist_1_link, shape: capsule, radius: 0.045, length: 0.0015, xyz: [0.0, 0.067, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: wrist_2_link, shape: capsule, radius: 0.04, length: 0.0678, xyz: [0.0, 0.0006, 0.0946], rpy: [1.5707963267948966, 0.0, 0.0]}
- {link: wrist_2_link, shape: capsule, radius: 0.045, length: 0.0036, xyz: [0.0, 0.0, 0.0661], rpy: [0.0, 0.0, 0.0]}
- {link: wrist_3_link, shape: capsule, radius: 0.0425, length: 0.0076, xyz: [0.0, 0.0612, 0.0], rpy: [1.5707963267948966, 0.0, 0.0]}
