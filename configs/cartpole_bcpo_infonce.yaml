# BCPO with the InfoNCE bottleneck encoder on cartpole.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_bcpo_infonce
encoder: {name: infonce, latent_dim: 2, auto_window: true}
