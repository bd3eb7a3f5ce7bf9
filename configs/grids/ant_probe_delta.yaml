# z carrying kappa on Ant. Offline, on 250 probe windows of Ant (the training episodes a 200k-step
# run has), the kl encoder's z held no kappa on new windows (ridge R^2 of kappa from z: -0.05)
# while a ridge regression on the raw windows reached 0.99. Two causes, both mended in the kl
# encoder: encoder.normalize_windows pooled its statistics over the window's k positions, which
# under the probe follow one shared path, so the episodes' small spread at each position stayed
# small (statistics per position now); and s' repeats the noisy start state s, so the encoder
# learned each episode's start rather than its mass (encoder.window_next_state: delta reads
# s' - s). With both, the same offline fit reaches R^2 0.79 (recent_episodes 100) and 0.82
# (every episode). Seeds 0-2, 200k steps, against DR (configs/grids/ant_levers_seeds.yaml's DR).
#   bcpo grid configs/grids/ant_probe_delta.yaml
#   bcpo embed runs/grids/ant_probe_delta/*/seed0 --grid ood
name: ant_probe_delta
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [probe_norm_delta_all]
    train.window_actions: [probe]
    encoder.normalize_windows: [true]
    encoder.window_next_state: [delta]
    train.recent_episodes: [1000]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
