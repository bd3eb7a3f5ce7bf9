# The locomotion study on Hopper (docs/results.md): the four methods (they differ in the encoder
# line only) x 3 seeds, 150k steps each, kappa (the global mass scale) trained in [0.75, 2.0] and
# evaluated over [0.5, 2.5]; then the extreme set [0.1, 5.0] per run.
#   bcpo grid configs/grids/hopper_methods.yaml      # two runs at a time on 2 cores
#   for r in runs/grids/hopper_methods/*/seed*/; do bcpo eval $r --grid extreme --episodes 3; done
#   bcpo report runs/grids/hopper_methods --by config
name: hopper_methods
configs: [../hopper_bcpo.yaml, ../hopper_dr.yaml, ../hopper_oracle.yaml,
          ../hopper_bcpo_infonce.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
