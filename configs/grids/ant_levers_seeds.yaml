# The three Ant levers that beat DR's seed 0 (configs/grids/ant_levers_more.yaml) on seeds 1 and
# 2, so that each has three seeds beside DR's three (docs/data/ant_walker2d_k10/ant_dr):
#   shift20    the window from step 10, training windows shifted 0..20 steps
#   updates10  10 encoder updates per episode instead of 50
#   beta1      beta annealed to 1 instead of 0.1
#   bcpo grid configs/grids/ant_levers_seeds.yaml
#   bcpo report docs/data/ant_levers_more docs/data/ant_levers_seeds docs/data/ant_walker2d_k10 \
#       --out reports/ant_levers --by lever --no-figures --metric in_dist_return ood_return
name: ant_levers_seeds
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [shift20, updates10, beta1]
    encoder.window_start: [10, 0, 0]
    train.encoder_window_shift: [20, 0, 0]
    train.encoder_updates: [50, 10, 50]
    train.beta_end: [0.1, 0.1, 1.0]
seeds: [1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
