# Humanoid at a real budget (issue 38, part 4), the BCPO half beside
# configs/grids/humanoid_300k_dr.yaml: BCPO (kl, latent 30) with the window fixed at k = 10, the
# seed's 50 encoder updates per 1000 environment steps (train.encoder_updates_per_steps, since
# Humanoid's episodes end early) in whole blocks (train.encoder_update_blocks), every fifth
# episode held out of the encoder's batches (mi_heldout in metrics.csv), seeds 0-2, 300k steps,
# one thread per run. The encoder's share of the wall time at these settings was 0.39 over a
# 20k-step run (configs/grids/humanoid_blocks.yaml). Checkpoints every 25k steps: the grid resumes
# where it stopped, so it can span sessions.
#   bcpo grid configs/grids/humanoid_300k_bcpo.yaml
#   for r in runs/grids/humanoid_300k_bcpo/*/seed*/; do bcpo eval $r --grid extreme --episodes 3; done
#   bcpo report runs/grids/humanoid_300k_dr runs/grids/humanoid_300k_bcpo --out reports/humanoid
name: humanoid_300k_bcpo
configs: [../humanoid_bcpo.yaml]
seeds: [0, 1, 2]
overrides: {encoder.auto_window: false, encoder.window: 10, train.encoder_updates_per_steps: 1000,
            train.encoder_update_blocks: true, train.mi_heldout_every: 5,
            train.total_steps: 300000, train.checkpoint_every: 25000, train.eval_every: 25000,
            train.threads: 1}
max_retries: 1
launcher: {name: local, jobs: 1}
