# SAC on Bullet Hopper at kappa = 1: hopper_sac.yaml on the bullet backend, with the budget of
# the Bullet learning check (150000 steps).
defaults: [hopper_sac.yaml]
name: hopper_sac_bullet
env:
  backend: bullet
train:
  total_steps: 150000
  eval_every: 25000
