# The Hopper row of the README's locomotion table from scratch, in one grid: BCPO with the window
# fixed at k = 10, DR and the oracle, seeds 0-4, 150k steps, kappa trained in [0.75, 2.0] and
# evaluated over [0.5, 2.5]; then the extreme set per run. The table itself came from four grids
# of one install (hopper_ablations' k10 cell, hopper_baselines_k10, hopper_confirm_k10,
# hopper_confirm_oracle; docs/results.md) with the same settings, budget and seeds; a build of
# today's code gives other bits than that install did. The 15 runs took 5.4 core-hours there.
#   bcpo grid configs/grids/hopper_k10.yaml
#   for r in runs/grids/hopper_k10/*/seed*; do bcpo eval $r --grid extreme --episodes 3 --seed ${r##*seed}; done
#   bcpo report runs/grids/hopper_k10 --by config
# The same grid on a Slurm cluster: configs/grids/hopper_k10_slurm.yaml (docs/cluster.md).
name: hopper_k10
configs: [../hopper_bcpo_k10.yaml, ../hopper_dr.yaml, ../hopper_oracle.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
