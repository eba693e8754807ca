# Slurm through hydra-submitit-launcher: one array job per sweep. Override any field, e.g.
#   python -m gandi.main -m hydra/launcher=slurm hydra.launcher.partition=cpu model=gan,gandi
defaults:
  - submitit_slurm
  - _self_
timeout_min: 120
cpus_per_task: 2        # eval.workers can use them; training itself is single-threaded
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 64
