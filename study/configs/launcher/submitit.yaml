# submitit: one SLURM array job of the tasks (cluster=slurm), or submitit's local
# executor (cluster=local), its stand-in on one machine. paths.cache_dir must be on a
# file system the compute nodes share.
name: submitit
cluster: slurm
folder: ${paths.log_dir}/submitit
timeout_min: 120
mem_gb: 4
slurm_partition: ""
threads_per_task: 1
