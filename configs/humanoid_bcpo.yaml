# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on humanoid.
# DR and oracle differ only in the encoder line.
defaults: [base/humanoid.yaml]
name: humanoid_bcpo
encoder: {name: kl, latent_dim: 30, auto_window: true}
