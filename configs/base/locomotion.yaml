# What the five locomotion tasks share: a global mass scale kappa trained over [0.75, 2.0] and
# evaluated over [0.5, 2.5] (the paper's ranges), SAC with the entropy weight tuned toward -|A|,
# a critic learning rate of 1e-3 and batches of 256 (on Hopper at kappa = 1 these took the return
# at 100k steps from 295 to about 2600-3000: docs/results.md), and the schedule.
context:
  sampler: uniform
  train: {kappa: [0.75, 2.0]}
  eval: {kappa: [0.5, 2.5]}
agent:
  name: sac
  tune_alpha: true
  critic_lr: 1e-3
train:
  warmup_steps: 5000
  batch_size: 256
  warmup_episodes: 10
  eval_every: 20000
  eval_episodes: 10
  eval_grid_episodes: 3
