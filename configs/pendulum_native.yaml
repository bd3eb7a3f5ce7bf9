defaults: [base/pendulum.yaml]
name: pendulum_native
train:
  total_steps: 20000
