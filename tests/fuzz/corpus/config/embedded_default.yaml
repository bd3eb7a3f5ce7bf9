# The embedded default of `bcpo` (`bcpo train` and `bcpo config check` with no config file):
# BCPO on CartPole (MuJoCo backend) with the paper's 3-D context (pole mass, pole half-length,
# cart mass). Training contexts are drawn uniformly from [0.75, 2.0] x each default; the final
# evaluation runs the deterministic policy over each feature's [0.5, 2.5] x default range and
# reports the in-distribution and out-of-distribution returns. The same run as
# configs/cartpole_bcpo.yaml, written out whole because the embedded text has no folder to
# resolve `defaults:` against.
name: cartpole_default
seed: 0
env:
  backend: mujoco
  task: cartpole
  max_steps: 500
context:
  sampler: uniform
  train:
    pole_mass: [0.075, 0.2]
    pole_length: [0.375, 1.0]
    cart_mass: [0.75, 2.0]
  eval:
    pole_mass: [0.05, 0.25]
    pole_length: [0.25, 1.25]
    cart_mass: [0.5, 2.5]
encoder:
  name: kl
  latent_dim: 2
  # Double the window k (10 -> 20 -> 40) while the I(C;Z) estimate stays under the Fano bound:
  # on CartPole this took BCPO's OOD return from 460 to 495 (docs/results.md).
  auto_window: true
agent:
  name: sac
  lr: 1e-3
train:
  total_steps: 30000
  warmup_steps: 1000
  warmup_episodes: 10
  eval_every: 2500
  eval_episodes: 10
  eval_grid_episodes: 3
