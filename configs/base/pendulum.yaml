# Gymnasium's Pendulum with a context of mass m, length l and gravity g.
env:
  backend: native
  task: pendulum
  max_steps: 200
context:
  sampler: uniform
  train:
    m: [0.75, 2.0]
    l: [0.75, 2.0]
    g: 10.0
