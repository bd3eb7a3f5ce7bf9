# BCPO (KL bottleneck encoder) on humanoid. DR and oracle differ only in the encoder line.
defaults: [base/humanoid.yaml]
name: humanoid_bcpo
encoder: {name: kl, latent_dim: 30}
