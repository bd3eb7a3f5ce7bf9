# The second half of configs/grids/ant_levers.yaml (see there), chosen after its start10 run:
# z held nothing about kappa on held-out episodes (mi_heldout 0, probe R^2 -0.03) while the
# in-sample estimate read 1.04 nats, so these levers aim at the encoder learning each of
# Ant's ~300 windows by heart:
#   shift20    the window from step 10 (after the drop), each training sample's window shifted
#              0..20 steps later (train.encoder_window_shift: 21 distinct windows per episode)
#   updates10  10 encoder updates per episode instead of 50
#   beta1      beta annealed to 1 instead of 0.1 (a tighter bottleneck)
#   bcpo grid configs/grids/ant_levers_more.yaml
name: ant_levers_more
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [shift20, updates10, beta1]
    encoder.window_start: [10, 0, 0]
    train.encoder_window_shift: [20, 0, 0]
    train.encoder_updates: [50, 10, 50]
    train.beta_end: [0.1, 0.1, 1.0]
seeds: [0]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
