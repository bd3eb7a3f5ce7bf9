# A small ablation: SAC's learning rate x its target-network rate on the native CartPole and
# Pendulum, 3 seeds (24 runs of a few seconds each): the grid file's features in one place.
#   bcpo grid configs/grids/sac_lr.yaml --dry-run      # list the runs, validate every config
#   bcpo grid configs/grids/sac_lr.yaml && bcpo report runs/grids/sac_lr --by agent.lr
name: sac_lr
configs: [../cartpole_sac.yaml, ../pendulum_sac.yaml]
axes:
  agent.lr: [1e-3, 3e-4]
zip:
  target: {agent.tau: [0.005, 0.02], train.eval_every: [1000, 2000]}
seeds: [0, 1, 2]
overrides: {train.total_steps: 4000, train.eval_grid_episodes: 2}
max_retries: 1
launcher: {name: local}
