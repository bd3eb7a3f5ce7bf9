# Part of the locomotion study on two more tasks (docs/results.md): BCPO (KL) against DR on Ant
# and Walker2d, 3 seeds each, 200k steps, kappa trained in [0.75, 2.0] and evaluated over
# [0.5, 2.5]; then the extreme set [0.1, 5.0] per run.
#   bcpo grid configs/grids/ant_walker2d.yaml      # two runs at a time on 2 cores
#   for r in runs/grids/ant_walker2d/*/seed*/; do bcpo eval $r --grid extreme --episodes 3; done
#   bcpo report runs/grids/ant_walker2d --by config
name: ant_walker2d
configs: [../ant_bcpo.yaml, ../ant_dr.yaml, ../walker2d_bcpo.yaml, ../walker2d_dr.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
