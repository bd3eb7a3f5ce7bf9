# BCPO (KL bottleneck encoder) on halfcheetah with the window fixed at k = 10 steps, the window
# chosen on Hopper by the ablation grid (configs/grids/hopper_ablations.yaml, docs/results.md):
# there the grown window (10 -> 40) cost out-of-distribution return and k = 10 fixed was best.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_bcpo_k10
encoder: {name: kl, latent_dim: 6, auto_window: false, window: 10}
