# MuJoCo ant with the global mass scale kappa (base/locomotion.yaml).
defaults: [locomotion.yaml]
env:
  backend: mujoco
  task: ant
train:
  total_steps: 1000000
