# CartPole on the MuJoCo backend with the paper's 3-D context (pole mass, pole half-length, cart
# mass): trained over [0.75, 2.0] x the default of each feature, evaluated out of distribution
# over [0.5, 2.5] x. SAC with lr 1e-3 (3e-4 plateaued near 270 within this budget; docs/results.md).
env:
  backend: mujoco
  task: cartpole
  max_steps: 500
context:
  sampler: uniform
  train:
    pole_mass: [0.075, 0.2]
    pole_length: [0.375, 1.0]
    cart_mass: [0.75, 2.0]
  eval:
    pole_mass: [0.05, 0.25]
    pole_length: [0.25, 1.25]
    cart_mass: [0.5, 2.5]
agent:
  name: sac
  lr: 1e-3
train:
  total_steps: 30000
  warmup_steps: 1000
  warmup_episodes: 10
  eval_every: 2500
  eval_episodes: 10
  eval_grid_episodes: 3
