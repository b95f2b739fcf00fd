# A tiny bench for tests: 2 objectives x 2 planners x 2 runs on one inline scenario.
# PRM/PRM* stop at max_milestones (repeatable bit for bit); time is only a safety cap.
name: tiny
objectives: [information, path_length]
planners: [PRM, PRMstar]
scenarios:
  - name: tiny_x
    config:
      name: tiny_x
      belief: {k: 16, std: [0.03, 0.0, 0.0]}
runs: 2
seed: 1
time: 20.0
max_milestones: 150
backend: processes
workers: 2
