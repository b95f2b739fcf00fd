# The README's main job: the x-uncertainty scenario of Fig. 1(b) on a roadmap of 600 milestones
# (about a minute on 2 cores, set-up included). Writes out/default/{result.json, trajectory.csv,
# figure.png, view.html}.
name: default
seed: 1
robot: {description: ur5_fivefinger}
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: cylinder, radius: 0.04, height: 0.2, position: [0.5, 0.1, 0.1]}
belief: {k: 32, std: [0.04, 0.0025, 0.0]}
observation: {eta: 1.0, lambda: 50.0, d_max: 0.05, noise_std: 0.1}
objective: {name: information}
planner: {type: geometric::PRMstar, time: 60.0, max_milestones: 600}
output: {dir: out/default}
