# BCPO with the InfoNCE bottleneck encoder on halfcheetah.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_bcpo_infonce
encoder: {name: infonce, latent_dim: 6, auto_window: true}
