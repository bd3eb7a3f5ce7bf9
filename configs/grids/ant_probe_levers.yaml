# Why z of configs/grids/ant_probe.yaml holds no kappa: its encoder fit nothing on new windows
# (decoder NLL near the prior's, z nearly constant), though a ridge regression reads kappa from
# the same probe windows with R^2 0.97 (examples/python/window_readout.py). An MLP given only 80
# of those windows, as the encoder's batches are (train.recent_episodes: 100, one in five held
# out), generalizes to R^2 -0.19 (raw) or 0.47 (standardized); given 270, 0.75 or 0.93. With
# the probe the windows no longer depend on the policy, so every episode of the run stays a
# valid sample: the encoder reads all of them (recent_episodes 1000) and standardized windows
# (encoder.normalize_windows). That alone collapsed to the prior (KL 0.03 nats by 95k steps,
# the decoder's NLL at the prior's): a bottleneck of beta up to 0.1 beats a signal the encoder has
# not found yet, so beta ends at 0.001 here. Seed 0, 200k steps, as ant_probe.
#   bcpo grid configs/grids/ant_probe_levers.yaml
#   bcpo embed runs/grids/ant_probe_levers/*/seed0 --grid ood
name: ant_probe_levers
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [probe_norm_all_beta1e-3]
    train.window_actions: [probe]
    encoder.normalize_windows: [true]
    train.recent_episodes: [1000]
    train.beta_end: [0.001]
seeds: [0]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
