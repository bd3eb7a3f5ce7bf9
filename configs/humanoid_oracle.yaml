# Oracle on humanoid: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/humanoid.yaml]
name: humanoid_oracle
encoder: {name: oracle}
