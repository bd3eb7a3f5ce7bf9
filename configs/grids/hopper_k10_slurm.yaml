# configs/grids/hopper_k10.yaml on a Slurm cluster (docs/cluster.md): BCPO with the window fixed
# at k = 10, DR and the oracle on Hopper, seeds 0-4, 150k steps; each run one task of a job
# array, one core. The two grids differ in their name and launcher only. On the project's 2-core
# machine these runs took 521-2204 s each on one thread (docs/results.md), so 4 hours per task
# leaves a wide margin; a run that reaches its limit checkpoints, requeues itself and resumes.
# Memory per run was not measured: add `mem:` where the cluster's default is small. Run folders
# must be on a file system that every node sees.
#   bcpo grid configs/grids/hopper_k10_slurm.yaml --dry-run    # the batch script, nothing submitted
#   bcpo grid configs/grids/hopper_k10_slurm.yaml              # submit from a login node
#   bcpo grid status runs/grids/hopper_k10_slurm
name: hopper_k10_slurm
configs: [../hopper_bcpo_k10.yaml, ../hopper_dr.yaml, ../hopper_oracle.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {train.total_steps: 150000, train.checkpoint_every: 50000}
max_retries: 1
launcher:
  name: slurm
  time: "04:00:00"
  cpus_per_task: 1
  signal_grace: 300
