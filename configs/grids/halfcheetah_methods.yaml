# The locomotion study on HalfCheetah (docs/results.md): the four methods (they differ in the
# encoder line only) x 3 seeds, 200k steps each, kappa (the global mass scale) trained in
# [0.75, 2.0] and evaluated over [0.5, 2.5]; then the extreme set [0.1, 5.0] per run.
#   bcpo grid configs/grids/halfcheetah_methods.yaml      # two runs at a time on 2 cores
#   for r in runs/grids/halfcheetah_methods/*/; do bcpo eval $r --grid extreme --episodes 3; done
#   bcpo report runs/grids/halfcheetah_methods --by config
name: halfcheetah_methods
configs: [../halfcheetah_bcpo.yaml, ../halfcheetah_dr.yaml, ../halfcheetah_oracle.yaml,
          ../halfcheetah_bcpo_infonce.yaml]
seeds: [0, 1, 2]
overrides: {train.total_steps: 200000, train.checkpoint_every: 50000}
max_retries: 1
launcher: {name: local, jobs: 2}
