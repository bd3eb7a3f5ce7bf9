# MuJoCo walker2d with the global mass scale kappa (base/locomotion.yaml).
defaults: [locomotion.yaml]
env:
  backend: mujoco
  task: walker2d
train:
  total_steps: 500000
