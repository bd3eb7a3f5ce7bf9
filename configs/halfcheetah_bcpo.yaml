# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on halfcheetah.
# DR and oracle differ only in the encoder line.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_bcpo
encoder: {name: kl, latent_dim: 6, auto_window: true}
