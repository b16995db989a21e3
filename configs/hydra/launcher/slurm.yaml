# @package hydra.launcher
# SLURM through hydra-submitit-launcher: the same `joinjax eval -m ...` command on a cluster.
#   joinjax eval -m experiment=ablations hydra/launcher=slurm hydra.launcher.partition=cpu
# One array task per Hydra job; each compiles its planner once (the persistent JAX cache,
# JOINJAX_JAX_CACHE on a shared disk, makes later tasks load it), so give every job several
# trials (n_seeds=10 seed='range(0,100,10)') rather than one. results_root should be an
# absolute path on a shared file system: rows are written there by the tasks and merged by
# the launching process at the end.
defaults:
  - submitit_slurm

timeout_min: 240
cpus_per_task: 2
tasks_per_node: 1
mem_gb: 8
nodes: 1
array_parallelism: 128
partition: null
setup: null            # e.g. ["source /path/to/joinjax/.venv/bin/activate"]
