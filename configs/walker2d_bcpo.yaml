# BCPO (KL bottleneck encoder) on walker2d. DR and oracle differ only in the encoder line.
defaults: [base/walker2d.yaml]
name: walker2d_bcpo
encoder: {name: kl, latent_dim: 6}
