defaults: [base.yaml, base/env.yaml]
seed: 3
agent: {name: td3}
#overrides
agent={name: sac, lr: 0.1}
seed=7
