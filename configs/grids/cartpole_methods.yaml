# The CartPole study of docs/results.md as a grid: the four methods (they differ in the encoder
# line only) x 3 seeds, 30000 steps each on MuJoCo CartPole with the 3-D context.
#   bcpo grid configs/grids/cartpole_methods.yaml     # two runs at a time on 2 cores
#   bcpo report runs/grids/cartpole_methods --by config
name: cartpole_methods
configs: [../cartpole_bcpo.yaml, ../cartpole_bcpo_infonce.yaml, ../cartpole_dr.yaml,
          ../cartpole_oracle.yaml]
seeds: [0, 1, 2]
max_retries: 1
launcher: {name: local, jobs: 2}
