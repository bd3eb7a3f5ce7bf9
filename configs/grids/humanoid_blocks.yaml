# What BCPO's encoder costs on Humanoid with N_enc tied to steps, with and without update blocks
# (issue: honest sufficiency, part 4: the encoder's share of the wall time <= 50%). BCPO k = 10
# (the window fixed: no growth, no pretraining after it), 50 encoder updates per 1000 steps,
# 20000 steps, one seed: a cost measurement, not a learning result.
#   per_episode_share  the updates of each episode right after it (its length's share)
#   blocks             the 50 updates of each 1000 steps together (train.encoder_update_blocks)
#   bcpo grid configs/grids/humanoid_blocks.yaml
#   bcpo report runs/grids/humanoid_blocks --by schedule --metric steps_per_second wall_seconds
name: humanoid_blocks
configs: [../humanoid_bcpo.yaml]
zip:
  schedule:
    labels: [per_episode_share, blocks]
    train.encoder_update_blocks: [false, true]
seeds: [0]
overrides: {encoder.auto_window: false, encoder.window: 10, train.encoder_updates_per_steps: 1000,
            train.total_steps: 20000, train.eval_every: 10000, train.checkpoint_every: 10000}
max_retries: 1
launcher: {name: local, jobs: 1}
