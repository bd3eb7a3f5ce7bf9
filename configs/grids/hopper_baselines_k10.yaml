# DR and the oracle on Hopper trained with the same install as the ablation grid's fixed-window
# cells (configs/grids/hopper_ablations.yaml, variant k10), so that BCPO with a 10-step window
# can be set against the baselines without a change of build between them (issue: BCPO where
# context matters, part 2 revisited). Same budget and evaluation as the ablations: 150k steps,
# kappa trained in [0.75, 2.0], the OOD grid [0.5, 2.5], then the extreme set per run.
#   bcpo grid configs/grids/hopper_baselines_k10.yaml
#   bcpo report runs/grids/hopper_baselines_k10 --by config
name: hopper_baselines_k10
configs: [../hopper_dr.yaml, ../hopper_oracle.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
