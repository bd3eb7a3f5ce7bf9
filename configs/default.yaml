# The embedded default of `bcpo` (`bcpo train` and `bcpo config check` with no config file):
# CartPole with the paper's 3-D context (pole mass, pole half-length, cart mass), contexts drawn
# uniformly from [0.75, 2.0] x each default for training and evaluated out of distribution over
# [0.5, 2.5] x default. Until the BCPO encoders land, the agent sees the state only: this is the
# domain-randomization baseline, trained with SAC.
name: cartpole_default
seed: 0
env:
  backend: native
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
  eval_every: 10000
  eval_episodes: 10
