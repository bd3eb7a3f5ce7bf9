# SAC on the analytic CartPole (continuous force, 500-step episodes) at its default context.
defaults: [base/cartpole.yaml]
name: cartpole_sac
context:
  train: {pole_mass: 0.1, pole_length: 0.5, cart_mass: 1.0}
agent:
  name: sac
  # 3e-4 (the paper's default) plateaus near 270 within 30k steps here: the pole stays up but
  # the cart drifts out; 1e-3 learns faster (docs/results.md).
  lr: 1e-3
train:
  total_steps: 30000
  warmup_steps: 1000
  # Two updates per step made 500 reliable: 500 on seeds 0, 1, 2, where one update per step gave
  # 243 on seed 0 (docs/results.md).
  updates_per_step: 2
  eval_every: 10000
  eval_episodes: 10
  # The policy of the best evaluation, as for every CartPole config: on Bullet, seed 0 scored
  # 500 at 10000 and 20000 steps and 453 at 30000 (docs/results.md).
  final_policy: best
