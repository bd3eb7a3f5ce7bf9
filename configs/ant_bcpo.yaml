# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on ant.
# DR and oracle differ only in the encoder line.
defaults: [base/ant.yaml]
name: ant_bcpo
encoder: {name: kl, latent_dim: 8, auto_window: true}
