# What the five locomotion tasks share: a global mass scale kappa trained over [0.75, 2.0] and
# evaluated over [0.5, 2.5] (the paper's ranges), SAC with the entropy weight tuned toward -|A|
# (it learned faster than the fixed 0.1 on Hopper: docs/results.md), and the schedule.
context:
  sampler: uniform
  train: {kappa: [0.75, 2.0]}
  eval: {kappa: [0.5, 2.5]}
agent:
  name: sac
  tune_alpha: true
train:
  warmup_steps: 5000
  warmup_episodes: 10
  eval_every: 20000
  eval_episodes: 10
  eval_grid_episodes: 3
