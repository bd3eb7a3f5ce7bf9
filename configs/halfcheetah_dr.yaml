# Domain randomization on halfcheetah: the agent sees the state only.
defaults: [base/halfcheetah.yaml]
name: halfcheetah_dr
encoder: {name: dr}
