# The main job with its sufficiency check on the held-out estimate (as
# configs/grids/cartpole_heldout.yaml) and the window filled by a probe sequence
# (train.window_actions: probe): do held-out windows of a known input carry the context, so
# that the check stops growing the window (it grew to 40 on every seed with the policy's
# actions), and does the main job still reach 475 on seeds 0-4?
# A full-range probe toppled the pole once the window grew to 40 (docs/results.md), so the probe
# pushes with a fifth of the force range (train.probe_scale: 0.2).
#   bcpo grid configs/grids/cartpole_heldout_probe.yaml
#   bcpo report runs/grids/cartpole_heldout_probe --by config --no-figures \
#       --metric in_dist_return ood_return mi_estimate mi_heldout
name: cartpole_heldout_probe
configs: [../cartpole_bcpo.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {train.mi_heldout_every: 5, train.sufficiency_estimate: heldout,
            train.window_actions: probe, train.probe_scale: 0.2}
launcher: {name: local, jobs: 2}
