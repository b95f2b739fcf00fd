name: bench
objectives: [information, nominal, path_length]
planners: [PRM, PRMstar, RRTstar, BITstar]
scenarios:
  - ../../configs/no_uncertainty.yaml
  - ../../configs/x_uncertainty.yaml
  - ../../configs/y_uncertainty.yaml
runs: 3
seed: 1
time: 5.0
max_milestones: 2000
overrides: {output: {figure: false, html: false}}
backend: processes
workers: 2
