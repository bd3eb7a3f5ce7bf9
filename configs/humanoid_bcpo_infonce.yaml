# BCPO with the InfoNCE bottleneck encoder on humanoid.
defaults: [base/humanoid.yaml]
name: humanoid_bcpo_infonce
encoder: {name: infonce, latent_dim: 30, auto_window: true}
