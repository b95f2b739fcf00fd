# Franka Panda + gripper (robots/panda, made by `robot init`), the x-uncertainty scenario of Fig. 1(b).
# 0.25 cm along the minor axis" is read as standard deviations (the numbers are lengths).
name: panda_x_uncertainty
seed: 1
robot:
  description: panda
  # hand 25 cm behind and 12 cm above the pre-grasp, same orientation (IK continuation:
  # python robots/scenario_start.py configs/panda_x_uncertainty.yaml)
  start: [-0.5111, 0.24, -0.7045, -2.5721, 1.2291, 1.2847, 1.0882]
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
# side grasp from 45 deg as the UR5's (head-on, approach_yaw 0, the elbow is folded near its limit at
# the pre-grasp and the hand cannot start 25 cm further back); jaws centred on the axis at grasp_standoff
grasp: {standoff: 0.05, grasp_standoff: 0.007, approach_yaw: 0.7854, candidates: 2}
output: {dir: out/panda_x_uncertainty, figure: true, html: true}
