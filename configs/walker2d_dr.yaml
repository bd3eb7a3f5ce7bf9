# Domain randomization on walker2d: the agent sees the state only.
defaults: [base/walker2d.yaml]
name: walker2d_dr
encoder: {name: dr}
