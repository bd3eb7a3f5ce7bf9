# BCPO (KL bottleneck encoder) on hopper. DR and oracle differ only in the encoder line.
defaults: [base/hopper.yaml]
name: hopper_bcpo
encoder: {name: kl, latent_dim: 4}
