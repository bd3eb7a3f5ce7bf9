# BCPO (KL bottleneck encoder) on cartpole. DR and oracle differ only in the encoder line.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_bcpo
encoder: {name: kl, latent_dim: 2}
