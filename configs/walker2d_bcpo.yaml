# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on walker2d.
# DR and oracle differ only in the encoder line.
defaults: [base/walker2d.yaml]
name: walker2d_bcpo
encoder: {name: kl, latent_dim: 6, auto_window: true}
