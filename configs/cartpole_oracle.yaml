# Oracle on cartpole: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/cartpole_mujoco.yaml]
name: cartpole_oracle
encoder: {name: oracle}
