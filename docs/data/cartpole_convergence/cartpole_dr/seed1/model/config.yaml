name: cartpole_dr
seed: 1
plugin_path: []
env:
  backend: mujoco
  task: cartpole
  max_steps: 500
  terminate_when_unhealthy: true
  raw_physics: false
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
  name: dr
agent:
  name: sac
  lr: 1e-3
  gamma: 0.998
  lr_schedule: linear
  lr_final: 0.1
  tune_alpha: true
  tau: 0.005
  alpha: 0.1
  log_std_min: -5
  log_std_max: 2
  max_grad_norm: 0
  actor_hidden: [256, 256]
  actor_norm: none
  actor_activation: relu
  critic_hidden: [256, 256]
  critic_norm: none
  critic_activation: relu
train:
  total_steps: 40000
  updates_per_step: 2
  latent: mean
  warmup_steps: 1000
  warmup_episodes: 10
  eval_every: 2500
  eval_episodes: 10
  eval_grid_episodes: 3
  encoder_batch_size: 128
  final_policy: best
  threads: 1
  batch_size: 128
  buffer_capacity: 500000
  flush_denormals: true
  log_every_seconds: 10
  tensorboard: true
  checkpoint_every: 0
  snapshot_every: 0
  eval_grid: ood
  encoder_pretrain_steps: 1000
  encoder_updates: 50
  encoder_updates_per_steps: 0
  encoder_update_blocks: false
  encoder_window_shift: 0
  recent_episodes: 100
  importance_clip: 0.2
  partial_windows: 0.25
  beta_start: 1e-04
  beta_end: 0.1
  beta_anneal_steps: 0
  mi_bins: 8
  fano_delta: 0.1
  window_patience: 20
  mi_heldout_every: 0
  sufficiency_estimate: in_sample
  window_actions: policy
  probe_seed: 0
