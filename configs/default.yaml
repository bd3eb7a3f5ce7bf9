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
  # A smaller trunk than the paper's [512, 512, 128] (the kl plugin's default, sized for
  # locomotion): CartPole's windows of 9 features a step need less. 53% of the multiply-adds per
  # window; BCPO's run 1.19x DR's wall time instead of 1.42x, and seeds 0-6 all end >= 475 in
  # and out of distribution (docs/results.md, docs/performance.md).
  hidden: [384, 256, 128]
agent:
  name: sac
  lr: 1e-3
  # gamma 0.998 puts the whole 500-step episode within the discount's horizon: with 0.995, 2 of
  # 10 seeds ended with a policy that fell after about 320 steps in most contexts.
  gamma: 0.998
  # The rates fall linearly to a tenth by the run's last update: with constant ones, a late
  # update could undo a good policy (seed 4 went from 500 to 426).
  lr_schedule: linear
  lr_final: 0.1
  # The entropy weight tuned toward -|A| (fixed at 0.1 before, when 2 of 10 seeds still fell
  # short at the edges of the context range: short poles, light carts).
  tune_alpha: true
train:
  # gamma 0.998, the rates' schedule, the tuned entropy weight, two SAC updates per step, 40000
  # steps and z as the encoder's mean: docs/results.md, "The main job, over seeds", has what
  # each did over seeds.
  total_steps: 40000
  updates_per_step: 2
  latent: mean
  warmup_steps: 1000
  warmup_episodes: 10
  eval_every: 2500
  eval_episodes: 10
  eval_grid_episodes: 3
  # The paper's batch of 128 for the encoder's updates too (256 before, a third of the run's
  # FLOPs): the main job takes 154-174 s, not 193-220 s, alone on the 2-core machine, and seeds
  # 0-4 still reach 475 (docs/results.md, "The main job, over seeds").
  encoder_batch_size: 128
  # The run's result is the policy of its best evaluation (the latest among equals), not its
  # last: SAC on CartPole held 500 for thousands of steps and then came apart in the last fifth
  # of the run on 3 of 10 seeds (docs/results.md, "The main job, over seeds").
  final_policy: best
