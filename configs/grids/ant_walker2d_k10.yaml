# Part 4 of the locomotion study (docs/results.md): BCPO (KL) with the window fixed at k = 10
# against DR on Walker2d and Ant, 3 seeds each, 200k steps, kappa trained in [0.75, 2.0] and
# evaluated over [0.5, 2.5]; then the extreme set [0.1, 5.0] per run. Walker2d first (cheaper);
# the grid resumes where it stopped, so it can span sessions.
#   bcpo grid configs/grids/ant_walker2d_k10.yaml      # two runs at a time on 2 cores
#   for r in runs/grids/ant_walker2d_k10/*/seed*/; do bcpo eval $r --grid extreme --episodes 3; done
#   bcpo report runs/grids/ant_walker2d_k10 --by config
name: ant_walker2d_k10
configs: [../walker2d_bcpo_k10.yaml, ../walker2d_dr.yaml, ../ant_bcpo_k10.yaml, ../ant_dr.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000}
max_retries: 1
launcher: {name: local, jobs: 2}
