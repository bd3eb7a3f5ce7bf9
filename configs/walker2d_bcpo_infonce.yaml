# BCPO with the InfoNCE bottleneck encoder on walker2d.
defaults: [base/walker2d.yaml]
name: walker2d_bcpo_infonce
encoder: {name: infonce, latent_dim: 6, auto_window: true}
