# The main job (configs/cartpole_bcpo.yaml, the embedded default's run) with the sufficiency check
# on the held-out I(C;Z) estimate (issue 38, part 1): one episode in 5 kept out of the encoder's
# batches, auto_window acting on their estimate. The default switches to it only if every seed
# still reaches 475 in distribution and out of distribution.
#   bcpo grid configs/grids/cartpole_heldout.yaml
#   bcpo report runs/grids/cartpole_heldout --by config
name: cartpole_heldout
configs: [../cartpole_bcpo.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {train.mi_heldout_every: 5, train.sufficiency_estimate: heldout}
launcher: {name: local, jobs: 2}
