# BCPO with the window fixed at k = 10 (the Hopper ablation's choice) against DR and the oracle
# on HalfCheetah, all three trained with one install (issue: BCPO where context matters, part 2
# revisited). Same budget and evaluation as configs/grids/halfcheetah_methods.yaml: 200k steps,
# kappa trained in [0.75, 2.0], the OOD grid [0.5, 2.5], then the extreme set per run.
#   bcpo grid configs/grids/halfcheetah_k10.yaml
#   bcpo report runs/grids/halfcheetah_k10 --by config
name: halfcheetah_k10
configs: [../halfcheetah_bcpo_k10.yaml, ../halfcheetah_dr.yaml, ../halfcheetah_oracle.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
