# BCPO (KL bottleneck encoder) on halfcheetah. DR and oracle differ only in the encoder line.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_bcpo
encoder: {name: kl, latent_dim: 6}
