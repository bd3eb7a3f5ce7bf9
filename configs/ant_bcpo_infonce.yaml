# BCPO with the InfoNCE bottleneck encoder on ant.
defaults: [base/ant.yaml]
name: ant_bcpo_infonce
encoder: {name: infonce, latent_dim: 8, auto_window: true}
