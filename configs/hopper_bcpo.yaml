# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on hopper.
# DR and oracle differ only in the encoder line.
defaults: [base/hopper.yaml]
name: hopper_bcpo
encoder: {name: kl, latent_dim: 4, auto_window: true}
