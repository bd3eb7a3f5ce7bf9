# Oracle on halfcheetah: z is the true context, normalized to [-1, 1] over its train range.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_oracle
encoder: {name: oracle}
