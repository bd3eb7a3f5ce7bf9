# BCPO on CartPole with engine randomization: each episode on MuJoCo, Bullet or Box2D (equally
# likely), the engine a context feature the encoder has to infer (docs/results.md, sim-to-sim).
defaults: [cartpole_bcpo.yaml]
name: cartpole_bcpo_mixture
env: {backend: mixture, backends: [mujoco, bullet, box2d]}
