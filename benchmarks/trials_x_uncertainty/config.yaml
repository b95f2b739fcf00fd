# configs/x_uncertainty.yaml with planner.max_milestones 300 (trial budget: one roadmap per trial).
# Fig. 1(b): uncertainty mostly along x. The paper's "variance of 4 cm along the major axis and
# 0.25 cm along the minor axis" is read as standard deviations (the numbers are lengths).
name: x_uncertainty
seed: 1
robot:
  description: ur5_fivefinger
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.04, height: 0.2, position: [0.5, 0.1, 0.1], rpy: [0.0, 0.0, 0.0]}
belief:
  k: 32
  std: [0.04, 0.0025, 0.0]
  axes_yaw: 0.0
  yaw_std: 0.0
observation: {eta: 1.0, lambda: 50.0, d_max: 0.05, noise_std: 0.1}
objective:
  name: information
  alpha: 1.0
  beta: 0.3
  gamma: 1.0
  delta: 1.0
planner:
  type: geometric::PRMstar
  time: 120.0
  max_milestones: 300
  simplify: false
grasp: {standoff: 0.02, candidates: 8}
output: {dir: benchmarks/trials_x_uncertainty, figure: false, html: false}
