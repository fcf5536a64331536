# tdhl tune --algo tactgnn: Table 1's learning rate and a factor of 3 either side (BENCHMARKS "Tuning")
steps: 20000
eval_trials: 10
grid:
  lr: [0.0001, 0.0003, 0.001]
