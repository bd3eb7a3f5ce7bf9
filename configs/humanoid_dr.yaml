# Domain randomization on humanoid: the agent sees the state only.
defaults: [base/humanoid.yaml]
name: humanoid_dr
encoder: {name: dr}
