# SAC on Box2D Hopper at kappa = 1: hopper_sac.yaml on the box2d backend, with the budget of the
# Box2D learning check (150000 steps).
defaults: [hopper_sac.yaml]
name: hopper_sac_box2d
env:
  backend: box2d
train:
  total_steps: 150000
  eval_every: 25000
