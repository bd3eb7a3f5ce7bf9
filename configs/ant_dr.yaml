# Domain randomization on ant: the agent sees the state only.
defaults: [base/ant.yaml]
name: ant_dr
encoder: {name: dr}
