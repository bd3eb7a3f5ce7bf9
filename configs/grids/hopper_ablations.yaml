# The paper's ablations of BCPO (KL) on Hopper, one factor at a time against the base
# configs/hopper_bcpo.yaml (beta annealed 1e-4 -> 0.1, uniform contexts, importance weights
# clipped to [0.8, 1.2], the window grown from k = 10): 9 variants x 3 seeds, 150k steps.
#   base          the config as it is
#   beta_fixed    no annealing: beta = 0.1 from the start
#   beta_to_0.9   annealed toward 1 (1e-4 -> 0.9; the seed's 0 < beta < 1): "increase toward 1
#                 for more minimal, robust codes", where it says z's clusters tighten
#   curriculum    the curriculum sampler (context bins opened by return)
#   curr_noclip   the curriculum with unclipped importance weights (with uniform contexts every
#                 weight is 1, so clipping is ablated under the curriculum)
#   k5 .. k40     a fixed window of k steps (auto_window off)
# Every run keeps a model snapshot each 10k steps (about 14 MB each, 15 per run), for the
# embedding over training (beta from its start to its end; docs/evaluation.md, --snapshot).
#   bcpo grid configs/grids/hopper_ablations.yaml
#   bcpo report runs/grids/hopper_ablations --by variant   # one group per variant, by label
name: hopper_ablations
configs: [../hopper_bcpo.yaml]
zip:
  variant:
    labels: [base, beta_fixed, beta_to_0.9, curriculum, curr_noclip, k5, k10, k20, k40]
    train.beta_start: [1e-4, 0.1, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4]
    train.beta_end: [0.1, 0.1, 0.9, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    context.sampler: [uniform, uniform, uniform, curriculum, curriculum, uniform, uniform, uniform,
                      uniform]
    train.importance_clip: [0.2, 0.2, 0.2, 0.2, 1e9, 0.2, 0.2, 0.2, 0.2]
    encoder.auto_window: [true, true, true, true, true, false, false, false, false]
    encoder.window: [10, 10, 10, 10, 10, 5, 10, 20, 40]
seeds: [0, 1, 2]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000, train.snapshot_every: 10000}
max_retries: 1
launcher: {name: local, jobs: 2}
