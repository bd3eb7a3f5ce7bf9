# Domain randomization on hopper: the agent sees the state only.
defaults: [base/hopper.yaml]
name: hopper_dr
encoder: {name: dr}
