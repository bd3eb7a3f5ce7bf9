# MuJoCo halfcheetah with the global mass scale kappa (base/locomotion.yaml).
defaults: [locomotion.yaml]
env:
  backend: mujoco
  task: halfcheetah
train:
  total_steps: 500000
