# The two encoders of configs/grids/humanoid_smoke.yaml again, at its 20000 steps, with N_enc
# tied to environment steps (train.encoder_updates_per_steps: 1000, the seed's 50 updates per
# 1000-step episode) instead of to episodes: Humanoid's first episodes last about 23 steps, so
# N_enc per episode made 2.2 encoder updates per step and the runs 4-5 steps/s (docs/results.md).
# A smoke test of the pipeline at 376-D observations, not a learning result.
#   bcpo grid configs/grids/humanoid_per_steps.yaml
#   bcpo report runs/grids/humanoid_per_steps --by config --metric steps_per_second wall_seconds
name: humanoid_per_steps
configs: [../humanoid_bcpo.yaml, ../humanoid_bcpo_infonce.yaml]
seeds: [0]
overrides: {train.total_steps: 20000, train.eval_every: 10000, train.checkpoint_every: 10000,
            train.encoder_updates_per_steps: 1000}
max_retries: 1
launcher: {name: local, jobs: 2}
