# Grid-search choices per algorithm, written by `tdhl tune --record` (validation seeds
# from 1,000,000; never the test seeds). `params` is what `tdhl reproduce` trains with.
bitouch:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/bitouch.yaml
  params:
    lr: 0.001
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -169.4836
  validation_success_rate: 0.6
dqn:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/dqn.yaml
  params:
    lr: 0.0003
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -1.2794
  validation_success_rate: 0.0
hlrl:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/hlrl.yaml
  params:
    lr: 0.0003
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: 0.5966
  validation_success_rate: 1.0
ppo:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/ppo.yaml
  params:
    lr: 0.0003
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -0.2547
  validation_success_rate: 0.0
single_modal:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/single_modal.yaml
  params:
    lr: 0.0003
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -325.8311
  validation_success_rate: 0.1
tactgnn:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/tactgnn.yaml
  params:
    lr: 0.001
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -5.7079
  validation_success_rate: 0.5
tactile_rl:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/tactile_rl.yaml
  params:
    lr: 0.0001
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -0.1528
  validation_success_rate: 0.0
tdhl:
  date: '2026-12-14'
  eval_trials: 10
  grid_file: configs/tune/tdhl.yaml
  params:
    lr: 0.003
  seeds:
  - 0
  steps: 20000
  task: peg_in_hole
  validation_return: -2.5231
  validation_success_rate: 0.4
