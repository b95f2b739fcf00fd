# The full benchmark: objectives x planners x scenarios x runs (seeds seed .. seed+runs-1).
# Scenario paths are resolved against this file's folder first, then the current folder.
# Run: ompl-infograsp bench configs/bench.yaml --out out/bench --workers 2
#      (or --backend dask --address tcp://scheduler:8786)
name: bench
objectives: [information, nominal, path_length]
planners: [PRM, PRMstar, RRTstar, BITstar]
scenarios:
  - no_uncertainty.yaml
  - x_uncertainty.yaml
  - y_uncertainty.yaml
runs: 10
seed: 1
time: 5.0             # planner.time for every run [s] (the budget of RRT*/BIT*; a cap for PRM)
max_milestones: 1000  # PRM/PRM* roadmap size
overrides: {}         # e.g. {belief: {k: 32}}: deep-merged into every scenario config
backend: processes
workers: 1
