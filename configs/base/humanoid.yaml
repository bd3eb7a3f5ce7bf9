# MuJoCo humanoid with the global mass scale kappa (base/locomotion.yaml).
defaults: [locomotion.yaml]
env:
  backend: mujoco
  task: humanoid
train:
  total_steps: 1000000
