# MuJoCo hopper with the global mass scale kappa (base/locomotion.yaml).
defaults: [locomotion.yaml]
env:
  backend: mujoco
  task: hopper
train:
  total_steps: 300000
