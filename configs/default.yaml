# The README's main job: the x-uncertainty scenario of Fig. 1(b) (a few seconds of planning on
# 2 cores). Writes out/default/{result.json, trajectory.csv, figure.png, view.html}.
name: default
seed: 1
robot:
  description: ur5_fivefinger
  start: [-1.0623, -2.1747, 2.4973, -0.3225, 1.2939, 0.0]
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.04, height: 0.2, position: [0.5, 0.1, 0.1]}
belief: {k: 32, std: [0.04, 0.0025, 0.0]}
observation: {eta: 1.0, lambda: 100.0, d_max: 0.015, noise_std: 0.1}
objective: {name: information}
planner: {type: geometric::PRM, time: 60.0, max_milestones: 2000, max_edge: 0.4, bounds_margin: 0.4}
sampler: {type: belief, fraction: 0.5}
grasp: {standoff: 0.05, grasp_standoff: 0.02, approach_yaw: 0.7854, candidates: 2}
output: {dir: out/default}
