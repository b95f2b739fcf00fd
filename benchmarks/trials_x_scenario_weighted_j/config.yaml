# Fig. 1(b): uncertainty mostly along x. The paper's "variance of 4 cm along the major axis and
# 0.25 cm along the minor axis" is read as standard deviations (the numbers are lengths).
name: x_uncertainty
seed: 1
robot:
  description: ur5_fivefinger
  # hand 25 cm behind and 12 cm above the pre-grasp, same orientation (IK continuation)
  start: [-1.0623, -2.1747, 2.4973, -0.3225, 1.2939, 0.0]
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.04, height: 0.2, position: [0.5, 0.1, 0.1], rpy: [0.0, 0.0, 0.0]}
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
  j_weighted: true         # J weighted by the belief (README "J counts every particle equally")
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
grasp: {standoff: 0.05, grasp_standoff: 0.02, approach_yaw: 0.7854, candidates: 2}   # side grasp from 45 deg
output: {dir: out/x_uncertainty, figure: true, html: true}
