# Oracle on walker2d: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/walker2d.yaml]
name: walker2d_oracle
encoder: {name: oracle}
