# Fig. 1(a): no uncertainty: all particles coincide with the most likely pose, Q = 0, J = 1,
# and the objective reduces to the paper's uncertainty-free c2 (d_Q = d).
name: no_uncertainty
seed: 1
robot:
  description: ur5_fivefinger
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.04, height: 0.2, position: [0.5, 0.1, 0.1], rpy: [0.0, 0.0, 0.0]}
belief:
  k: 32
  std: [0.0, 0.0, 0.0]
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
  max_milestones: 1000
  simplify: false
grasp: {standoff: 0.02, candidates: 8}
output: {dir: out/no_uncertainty, figure: true, html: true}
