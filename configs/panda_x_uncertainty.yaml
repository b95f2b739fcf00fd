# Franka Panda + gripper (robots/panda, made by `robot init`), the x-uncertainty scenario of Fig. 1(b).
# 0.25 cm along the minor axis" is read as standard deviations (the numbers are lengths).
name: panda_x_uncertainty
seed: 1
robot:
  description: panda
  # the pre-grasp IK solution moved back: palm 6.5 cm behind and 2 cm above the pre-grasp
  start: [0.6806, 0.2494, -0.493, -3.0008, -2.8973, 1.6828, 1.0647]
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.03, height: 0.2, position: [0.5, 0.0, 0.1], rpy: [0.0, 0.0, 0.0]}
belief:
  k: 32
  std: [0.04, 0.0025, 0.0]
  axes_yaw: 0.0
  yaw_std: 0.0
# d_max < the pre-grasp stand-off: at the goal no sensor is in range of p^1, so J rewards the
# approach itself, not merely arriving.
observation: {eta: 1.0, lambda: 100.0, d_max: 0.015, noise_std: 0.1}
objective:
  name: information
  alpha: 1.0
  beta: 1.0
  gamma: 1.0
  delta: 1.0
planner:
  type: geometric::PRM          # the paper's planner (PRM + A*)
  time: 60.0
  max_milestones: 2000
  max_edge: 0.4            # the paper's neighbour threshold [rad]
  bounds_margin: 0.4       # sample the root-goal joint box widened by this [rad]
  simplify: false
# PRM's milestones: half uniform, half around the grasp hypotheses (the goal moved with the palm to
# each particle, README "Roadmap sampling"): the sweeps J rewards must be in the roadmap to be chosen.
sampler: {type: belief, fraction: 0.5}
grasp: {standoff: 0.05, grasp_standoff: 0.007, approach_yaw: 0.0, candidates: 2}   # jaws centred on the axis at grasp_standoff
output: {dir: out/panda_x_uncertainty, figure: true, html: true}
