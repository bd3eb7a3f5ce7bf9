# Oracle on ant: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/ant.yaml]
name: ant_oracle
encoder: {name: oracle}
