# The ceiling for BCPO on Ant: the oracle (the agent given the true kappa) at the budget and
# evaluation of configs/grids/ant_probe_delta.yaml and DR's runs (docs/data/ant_walker2d_k10).
# With the probe and s' - s windows BCPO's z holds kappa (probe R^2 0.92-0.95) yet its returns
# only match DR's out of distribution: does knowing the mass lift the returns at 200k steps?
#   bcpo grid configs/grids/ant_oracle.yaml
#   bcpo eval RUN --grid extreme --episodes 3 --seed S      # on each run
name: ant_oracle
configs: [../ant_oracle.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.threads: 1}
max_retries: 1
launcher: {name: local, jobs: 2}
