# CartPole with the paper's 3-D context (pole mass, pole half-length, cart mass): trained over
# [0.75, 2.0] x the default of each feature, evaluated out of distribution over [0.5, 2.5] x.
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
