# Does a known input make z carry kappa on Ant? With train.window_actions: probe, the 10 steps
# of every episode's window play one fixed action sequence instead of the policy's sampled
# actions (algorithms/include/bcpo/window_plan.hpp). Under random actions a linear read-out of
# kappa from Ant's 10-step windows has R^2 below 0, under one fixed sequence 0.98
# (docs/results.md, "Ant: which lever makes z carry kappa"). BCPO k = 10 otherwise as
# configs/ant_bcpo_k10.yaml, against the DR seeds of configs/grids/ant_walker2d_k10.yaml.
#   bcpo grid configs/grids/ant_probe.yaml
#   for r in runs/grids/ant_probe/*/seed*; do bcpo embed $r --grid ood; done
#   bcpo report runs/grids/ant_probe docs/data/ant_walker2d_k10 --out reports/ant_probe \
#       --by config lever --no-figures --metric in_dist_return ood_return embed_probe_r2.kappa
name: ant_probe
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [probe]
    train.window_actions: [probe]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
