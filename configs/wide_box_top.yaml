# A top grasp (grasp.approach: top) of a box too low and too wide for a side grasp: 22 cm long,
# 6 cm tall (a side grasp at its mid-height puts the hand in the table: no collision-free
# pre-grasp), with Fig. 1(b)'s x uncertainty across its short side, which the grasp closes over.
name: wide_box_top
seed: 1
robot:
  description: ur5_fivefinger
  # hand 25 cm back towards the base and 12 cm above the pre-grasp, same orientation (IK
  # continuation: python robots/scenario_start.py configs/wide_box_top.yaml)
  start: [-0.0393, -1.5261, 1.9861, -0.4599, -1.9591, -1.5708]
scene:
  table: {size: [1.0, 1.2, 0.05], position: [0.7, 0.0, -0.025]}
  object: {shape: box, size: [0.07, 0.22, 0.06], position: [0.5, 0.1, 0.03], rpy: [0.0, 0.0, 0.0]}
belief:
  k: 32
  std: [0.04, 0.0025, 0.0]
  axes_yaw: 0.0
  yaw_std: 0.0
# d_max (3.5 cm) < the pre-grasp stand-off (5 cm): at the goal no sensor is in range of p^1, so J
# rewards the descent itself, not merely arriving.
observation: {eta: 1.0, lambda: 100.0, d_max: 0.035, noise_std: 0.1}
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
# palm 5 cm above the box top, palm x (along the fingers) across the box's short side
# (grasp.approach_yaw unset: the narrower horizontal axis, pointing away from the base);
# the palm moves down to 2 cm above the top before the fingers close over the long sides.
grasp: {approach: top, standoff: 0.05, grasp_standoff: 0.02, candidates: 4}
output: {dir: out/wide_box_top, figure: true, html: true}
