# @package hydra.launcher
# A SLURM cluster (hydra-submitit-launcher): hydra/launcher=slurm hydra.launcher.partition=NAME
defaults:
  - submitit_slurm
timeout_min: 60         # wall-clock limit per job
cpus_per_task: 4        # cores per job
gpus_per_node: 0        # the MLP needs none; set 1 for the CNN on a GPU partition
mem_gb: 8               # memory per job
nodes: 1                # one node per job
partition: null         # your cluster's partition (required by most clusters)
