# SLURM cluster through submitit (pip install hydra-submitit-launcher):
#   python -m jaxarrival.optimize -m hydra/launcher=slurm population=baseline,case1,case2 optimizer=cmaes parameterization.order=4,6,8
# One job per allocation; each writes only inside its own output directory.
defaults:
  - submitit_slurm
timeout_min: 60
nodes: 1
tasks_per_node: 1
cpus_per_task: 16
mem_gb: 16
partition: null     # set your partition
array_parallelism: 64
setup:
  - export JAXARRIVAL_CPU_DEVICES=16
