# The main job (BCPO, configs/cartpole_bcpo.yaml: configs/default.yaml's run) against DR on the
# same CartPole, seeds 0-4: the CartPole row of the convergence table in docs/results.md (steps
# to 80% of the final return, and to a fixed return, from the evaluations every 2500 steps).
#   bcpo grid configs/grids/cartpole_convergence.yaml
#   bcpo report runs/grids/cartpole_convergence --by config --no-figures \
#       --metric final_eval_return steps_to_80 steps_to_return=400
name: cartpole_convergence
configs: [../cartpole_bcpo.yaml, ../cartpole_dr.yaml]
seeds: [0, 1, 2, 3, 4]
max_retries: 1
launcher: {name: local, jobs: 2}
