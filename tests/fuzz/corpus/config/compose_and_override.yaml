defaults: [base.yaml]
name: run
encoder: {name: dr}
#overrides
agent.lr=1e-3
encoder.name=kl
context.train.kappa=[0.5, 2.0]
