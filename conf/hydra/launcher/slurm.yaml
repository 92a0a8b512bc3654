# Cluster sweeps on SLURM through Hydra's submitit launcher: `python -m metaopt -m hydra/launcher=slurm ...`.
# One job per Hydra job; adjust partition, time and memory to your cluster (override on the command line:
# hydra.launcher.partition=NAME hydra.launcher.timeout_min=30).
defaults:
  - submitit_slurm

timeout_min: 30        # a paper mission takes seconds; a long ablation job minutes
cpus_per_task: 1       # the optimizers are single-threaded
tasks_per_node: 1
mem_gb: 2
nodes: 1
partition: null
array_parallelism: 64  # jobs of the array that may run at once
name: metaopt
