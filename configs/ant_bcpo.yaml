# BCPO (KL bottleneck encoder) on ant. DR and oracle differ only in the encoder line.
defaults: [base/ant.yaml]
name: ant_bcpo
encoder: {name: kl, latent_dim: 8}
