# tdhl tune --algo hlrl: Table 1's learning rate and a factor of 3 either side (BENCHMARKS "Tuning");
# the single-valued fields are the quick preset's small-budget batches (20k ticks ~ 15 episodes)
steps: 20000
eval_trials: 10
grid:
  lr: [0.0003, 0.001, 0.003]
  batch_size: [16]
  epochs: [8]
  minibatches: [2]
  round_episodes: [8]
