# SLURM through the snakemake-executor-plugin-slurm (installed by environment.lock):
#   snakemake --workflow-profile workflow/profiles/slurm
# Edit the account/partition below for your cluster. Each rule's threads become --cpus-per-task.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-triggers: [mtime, params, input, software-env]
default-resources:
  slurm_account: "your_account"
  slurm_partition: "cpu"
  runtime: 60          # minutes
  mem_mb: 8000
set-resources:
  world:
    runtime: 120
