# SAC on the analytic CartPole (continuous force, 500-step episodes) at its default context.
defaults: [base/cartpole.yaml]
name: cartpole_sac
context:
  train: {pole_mass: 0.1, pole_length: 0.5, cart_mass: 1.0}
agent:
  name: sac
train:
  total_steps: 30000
  warmup_steps: 1000
  eval_every: 10000
  eval_episodes: 10
