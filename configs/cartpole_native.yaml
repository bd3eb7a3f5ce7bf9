# CartPole on the analytic backend, uniform contexts. Agent and encoder sections join as those
# plugins land.
defaults: [base/cartpole.yaml]
name: cartpole_native
train:
  total_steps: 30000
