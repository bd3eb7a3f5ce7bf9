# BCPO with the InfoNCE bottleneck encoder on hopper.
defaults: [base/hopper.yaml]
name: hopper_bcpo_infonce
encoder: {name: infonce, latent_dim: 4, auto_window: true}
