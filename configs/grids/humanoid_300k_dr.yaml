# Humanoid at a real budget (issue 38, part 4), the DR half: domain randomization, seeds 0-2,
# 300k steps, one thread per run, kappa trained in [0.75, 2.0] and evaluated over [0.5, 2.5];
# then the extreme set [0.1, 5.0] per run. BCPO's half runs as its own grid once its encoder's
# cost is down; `bcpo report A B --out` pools the two. Checkpoints every 25k steps: the grid
# resumes where it stopped, so it can span sessions.
#   bcpo grid configs/grids/humanoid_300k_dr.yaml
#   for r in runs/grids/humanoid_300k_dr/*/seed*/; do bcpo eval $r --grid extreme --episodes 3; done
name: humanoid_300k_dr
configs: [../humanoid_dr.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 300000, train.checkpoint_every: 25000, train.eval_every: 25000,
            train.threads: 1}
max_retries: 1
launcher: {name: local, jobs: 1}
