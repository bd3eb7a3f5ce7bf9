# The oracle on the seeds of configs/grids/hopper_confirm_k10.yaml (3 and 4), which took no part
# in choosing BCPO's k = 10: with it, BCPO k = 10, DR and the oracle all have seeds 0-4 on Hopper.
# Same budget and evaluation; run with the install that ran the other two Hopper k = 10 grids
# (dcce0ac), so that no change of build lies between the methods (docs/results.md).
#   bcpo grid configs/grids/hopper_confirm_oracle.yaml
#   bcpo report runs/grids/hopper_confirm_oracle --by config
name: hopper_confirm_oracle
configs: [../hopper_oracle.yaml]
seeds: [3, 4]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
