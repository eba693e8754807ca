# submitit's local executor: the same job files and logs as on Slurm, run on this machine.
defaults:
  - submitit_local
  - _self_
timeout_min: 60
cpus_per_task: 1
mem_gb: 4
