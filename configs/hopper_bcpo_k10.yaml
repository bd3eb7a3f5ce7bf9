# BCPO (KL bottleneck encoder) on hopper with the window fixed at k = 10 steps: the ablation grid
# (configs/grids/hopper_ablations.yaml) found the grown window (10 -> 40) costs out-of-distribution
# return on Hopper, and k = 10 fixed the best of k in {5, 10, 20, 40} (docs/results.md).
defaults: [base/hopper.yaml]
name: hopper_bcpo_k10
encoder: {name: kl, latent_dim: 4, auto_window: false, window: 10}
