# BCPO (KL bottleneck encoder, window k grown while I(C;Z) stays under the Fano bound) on cartpole.
# DR and oracle differ only in the encoder line.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_bcpo
# The trunk of the main job (configs/default.yaml): smaller than the paper's, for CartPole.
encoder: {name: kl, latent_dim: 2, auto_window: true, hidden: [384, 256, 128]}
