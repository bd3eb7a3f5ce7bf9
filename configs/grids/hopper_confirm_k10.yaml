# BCPO with a fixed 10-step window against DR on Hopper, on seeds that took no part in choosing
# k = 10 (the ablation grid chose it on seeds 0-2): the check that the choice is not the seeds'
# luck. Same budget, evaluation and install as configs/grids/hopper_baselines_k10.yaml.
#   bcpo grid configs/grids/hopper_confirm_k10.yaml
#   bcpo report runs/grids/hopper_confirm_k10 --by config
name: hopper_confirm_k10
configs: [../hopper_bcpo_k10.yaml, ../hopper_dr.yaml]
seeds: [3, 4]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
