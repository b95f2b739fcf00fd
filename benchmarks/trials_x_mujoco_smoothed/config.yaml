# configs/x_uncertainty.yaml with trials.smooth: true (each planned path smoothed under its objective before execution)
name: x_uncertainty_smoothed
seed: 1
robot:
  description: ur5_fivefinger
  start:
  - -1.0623
  - -2.1747
  - 2.4973
  - -0.3225
  - 1.2939
  - 0.0
scene:
  table:
    size:
    - 1.0
    - 1.2
    - 0.05
    position:
    - 0.7
    - 0.0
    - -0.025
  object:
    shape: cylinder
    radius: 0.04
    height: 0.2
    position:
    - 0.5
    - 0.1
    - 0.1
    rpy:
    - 0.0
    - 0.0
    - 0.0
belief:
  k: 32
  std:
  - 0.04
  - 0.0025
  - 0.0
  axes_yaw: 0.0
  yaw_std: 0.0
observation:
  eta: 1.0
  lambda: 100.0
  d_max: 0.015
  noise_std: 0.1
objective:
  name: information
  alpha: 1.0
  beta: 1.0
  gamma: 1.0
  delta: 1.0
planner:
  type: geometric::PRM
  time: 60.0
  max_milestones: 2000
  max_edge: 0.4
  bounds_margin: 0.4
  simplify: false
sampler:
  type: belief
  fraction: 0.5
grasp:
  standoff: 0.05
  grasp_standoff: 0.02
  approach_yaw: 0.7854
  candidates: 2
output:
  dir: out/x_uncertainty_smoothed
  figure: true
  html: true
trials:
  smooth: true
