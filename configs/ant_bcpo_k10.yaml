# BCPO (KL bottleneck encoder) on ant with the window fixed at k = 10 steps, the window the
# Hopper ablation grid chose (configs/grids/hopper_ablations.yaml) and that held on HalfCheetah
# (configs/grids/halfcheetah_k10.yaml; docs/results.md): a declared choice for BCPO, not tuned
# on ant.
defaults: [base/ant.yaml]
name: ant_bcpo_k10
encoder: {name: kl, latent_dim: 8, auto_window: false, window: 10}
