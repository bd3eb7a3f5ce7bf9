# Which lever makes BCPO's z carry Ant's mass scale kappa (issue: honest sufficiency, part 3).
# BCPO k = 10 on Ant (configs/ant_bcpo_k10.yaml) with one change per lever, one seed, 200k
# steps, every fifth episode held out of the encoder's batches (train.mi_heldout_every: 5), so
# that metrics.csv's mi_heldout says what z holds about kappa on episodes it never trained on:
#   k10        the config as it is (the baseline, with the held-out episodes)
#   start10    the window starts 10 steps (0.5 s) after the reset: after the drop onto the legs,
#              which gravity makes the same at every mass (encoder.window_start)
#   k40        a 40-step window from the reset (the drop and 1.5 s after it)
# More levers, chosen after this grid's first run: configs/grids/ant_levers_more.yaml.
#   bcpo grid configs/grids/ant_levers.yaml
#   bcpo embed runs/grids/ant_levers/<cell>/seed0 --grid ood   # the probe R^2 of kappa from z
#   (each lever's cell folder is named in runs/grids/ant_levers/grid.json)
name: ant_levers
configs: [../ant_bcpo_k10.yaml]
zip:
  lever:
    labels: [start10, k10, k40]
    encoder.window_start: [10, 0, 0]
    encoder.window: [10, 10, 40]
seeds: [0]
overrides: {train.total_steps: 200000, train.checkpoint_every: 25000, train.mi_heldout_every: 5}
max_retries: 1
launcher: {name: local, jobs: 1}
