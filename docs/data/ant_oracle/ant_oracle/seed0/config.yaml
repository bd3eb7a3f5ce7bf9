name: ant_oracle
seed: 0
plugin_path: []
env:
  backend: mujoco
  task: ant
  terminate_when_unhealthy: true
  raw_physics: false
context:
  sampler: uniform
  train:
    kappa: [0.75, 2.0]
  eval:
    kappa: [0.5, 2.5]
encoder:
  name: oracle
agent:
  name: sac
  tune_alpha: true
  critic_lr: 1e-3
  gamma: 0.99
  tau: 0.005
  alpha: 0.1
  lr: 3e-04
  lr_schedule: constant
  lr_final: 0.1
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
  warmup_steps: 5000
  batch_size: 256
  warmup_episodes: 10
  eval_every: 20000
  eval_episodes: 10
  eval_grid_episodes: 3
  total_steps: 200000
  checkpoint_every: 25000
  threads: 1
  buffer_capacity: 500000
  updates_per_step: 1
  flush_denormals: true
  log_every_seconds: 10
  tensorboard: true
  final_policy: last
  snapshot_every: 0
  eval_grid: ood
  encoder_pretrain_steps: 1000
  encoder_updates: 50
  encoder_updates_per_steps: 0
  encoder_update_blocks: false
  encoder_batch_size: 256
  encoder_window_shift: 0
  recent_episodes: 100
  importance_clip: 0.2
  partial_windows: 0.25
  beta_start: 1e-04
  beta_end: 0.1
  beta_anneal_steps: 0
  latent: sample
  mi_bins: 8
  fano_delta: 0.1
  window_patience: 20
  mi_heldout_every: 0
  sufficiency_estimate: in_sample
  window_actions: policy
  probe_seed: 0
  probe_scale: 1
