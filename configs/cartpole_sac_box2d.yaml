# SAC on Box2D CartPole at its default context: cartpole_sac.yaml on the box2d backend (the
# learning check of the Box2D backend).
defaults: [cartpole_sac.yaml]
name: cartpole_sac_box2d
env:
  backend: box2d
