# SAC on MuJoCo Hopper at kappa = 1 (the learning check of the MuJoCo backend).
name: hopper_sac
env:
  backend: mujoco
  task: hopper
context:
  sampler: uniform
  train: {kappa: 1.0}
agent:
  name: sac
  # Tuning alpha toward -|A| learned faster than the fixed 0.1 here (final evaluation at 100k
  # steps: 717 vs 295), and a critic learning rate of 1e-3 with batches of 256 faster still
  # (2992 and 2631 for seeds 0 and 1; docs/results.md).
  tune_alpha: true
  critic_lr: 1e-3
train:
  total_steps: 100000
  warmup_steps: 5000
  batch_size: 256
  eval_every: 20000
  eval_episodes: 10
