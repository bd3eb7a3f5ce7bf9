# Oracle on hopper: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/hopper.yaml]
name: hopper_oracle
encoder: {name: oracle}
