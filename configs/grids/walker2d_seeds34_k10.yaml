# Walker2d, BCPO k = 10 against DR on seeds 3 and 4: configs/grids/ant_walker2d_k10.yaml's
# Walker2d seeds 0-2 split the two methods by seed and by metric (docs/results.md), so two more
# seeds, with the same budget, evaluation and install.
#   bcpo grid configs/grids/walker2d_seeds34_k10.yaml
#   bcpo report runs/grids/walker2d_seeds34_k10 --by config
name: walker2d_seeds34_k10
configs: [../walker2d_bcpo_k10.yaml, ../walker2d_dr.yaml]
seeds: [3, 4]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000}
max_retries: 1
launcher: {name: local, jobs: 2}
