# Domain randomization on cartpole: the agent sees the state only.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_dr
encoder: {name: dr}
