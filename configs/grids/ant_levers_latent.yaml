# Is the lift of Ant's updates10 lever over DR (docs/results.md, "Ant: which lever makes z carry
# kappa") the noise of z's per-episode sample? updates10 leaves z's mean nearly constant across
# episodes; with train.latent: mean the agent gets that mean, without the sample's noise. If
# these runs fall back to DR's returns, the noise did the lifting.
#   bcpo grid configs/grids/ant_levers_latent.yaml
#   bcpo report docs/data/ant_levers_latent docs/data/ant_levers_seeds docs/data/ant_levers_more \
#       docs/data/ant_walker2d_k10 --out reports/ant_latent --by lever --no-figures \
#       --metric in_dist_return ood_return
name: ant_levers_latent
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [updates10_mean]
    train.encoder_updates: [10]
    train.latent: [mean]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
