# SAC on Bullet CartPole at its default context: cartpole_sac.yaml on the bullet backend (the
# learning check of the Bullet backend).
defaults: [cartpole_sac.yaml]
name: cartpole_sac_bullet
env:
  backend: bullet
