# SAC on the analytic CartPole (continuous force, 500-step episodes) at its default context.
defaults: [base/cartpole.yaml]
name: cartpole_sac
context:
  train: {pole_mass: 0.1, pole_length: 0.5, cart_mass: 1.0}
agent:
  name: sac
  # 3e-4 (the paper's default) plateaus near 270 within 30k steps here: the pole stays up but
  # the cart drifts out; 1e-3 reaches 500 (docs/results.md).
  lr: 1e-3
train:
  total_steps: 30000
  warmup_steps: 1000
  eval_every: 10000
  eval_episodes: 10
