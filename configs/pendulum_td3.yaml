# TD3 on the analytic pendulum at its default context (m = l = 1, g = 10).
defaults: [base/pendulum.yaml]
name: pendulum_td3
context:
  train: {m: 1.0, l: 1.0, g: 10.0}
agent:
  name: td3
train:
  total_steps: 20000
  warmup_steps: 1000
  eval_every: 5000
  eval_episodes: 10
