# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on cartpole.
# DR and oracle differ only in the encoder line.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_bcpo
encoder: {name: kl, latent_dim: 2, auto_window: true}
