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
train:
  total_steps: 100000
  warmup_steps: 5000
  eval_every: 20000
  eval_episodes: 10
