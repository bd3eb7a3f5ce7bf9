# A smoke test of the whole pipeline at Humanoid's 376-D observations: each of the four methods
# for one seed and 20k steps (warm-up, updates, evaluations, the grid, checkpoints), for the
# steps per second of each (`bcpo report runs/grids/humanoid_smoke --by config --metric
# steps_per_second wall_seconds`); not a learning result.
#   bcpo grid configs/grids/humanoid_smoke.yaml
name: humanoid_smoke
configs: [../humanoid_bcpo.yaml, ../humanoid_dr.yaml, ../humanoid_oracle.yaml,
          ../humanoid_bcpo_infonce.yaml]
seeds: [0]
overrides: {train.total_steps: 20000, train.eval_every: 10000, train.checkpoint_every: 10000}
max_retries: 1
launcher: {name: local, jobs: 2}
