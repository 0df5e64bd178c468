# SLURM profile (snakemake-executor-plugin-slurm; `pip install -e ".[workflow,slurm]"`).
#
#   SBATCH_ACCOUNT=<account> SBATCH_PARTITION=<partition> \
#     .venv/bin/snakemake --workflow-profile profiles/slurm --configfile config/paper.yaml
#
# It replaces profiles/default (Snakemake applies one workflow profile), so the settings of that
# profile that matter on a cluster are repeated here. docs/guide/cluster.md explains the
# choices; tests/test_slurm.py runs the tiny config through this profile on a real (local)
# slurmctld + slurmd.
#
# What is submitted: the solve rules `reference` (1 job per variant), `shard` (one job per
# shard, submitted together as one SLURM array job) and, with study.certify on, `certify` (one
# job per shard, each submitted as soon as its shard is written: not an array). Their cpus (threads: 1), memory and wall time
# come from the study config's `resources:` section (config/*.yaml), times the attempt number on
# a retry. Every other rule takes seconds and is a `localrules` rule (workflow/rules/common.smk):
# it runs on the submitting host, with no queue wait.
#
# Account and partition are the user's: the standard sbatch variables SBATCH_ACCOUNT and
# SBATCH_PARTITION are read here and passed as the resources slurm_account / slurm_partition (the
# plugin would otherwise guess an account from sacct and take the cluster's default partition).
# Or give them on the command line: --default-resources slurm_account=... slurm_partition=...
# (that list replaces the one below, so repeat mem_mb and runtime).
#
# Job status: the plugin's default is sacct (job accounting), right for real clusters. A cluster
# without slurmdbd needs `--slurm-status-command squeue` on the command line (the CI test does).
#
# Shared file system: jobs and the submitting host must see the same working directory and the
# same Python environment (.venv); each shard writes its own HDF5 file (a temporary file in the
# same directory, then an atomic rename) and the merge reads them after every shard has finished,
# so no file is ever opened by two processes and no file locks are needed: HDF5's locks (flock),
# unreliable or missing on NFS and Lustre, are switched off for every job below.
__use_yte__: true
__definitions__:
  - import os
  # Evaluated once by the submitting Snakemake; the jobs inherit it (the plugin submits with
  # --export=ALL). An explicit setting in the caller's environment wins.
  - os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

executor: slurm
jobs: 100                 # jobs queued or running at once (array tasks count one each)
local-cores: 2            # for the localrules on the submitting host
retries: 2                # a job that failed (node failure, time-out, out of memory) is resubmitted
keep-going: true          # one failed shard does not stop the others
latency-wait: 60          # seconds to wait for outputs to appear on a network file system
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
rerun-triggers: [mtime, params, input, software-env, code]

# The shards of a study are submitted as one array job (the plugin waits until every shard is
# ready, which they are at once after OP_ref). The plugin gives all tasks the request of the job
# it lists first, so every shard asks for the largest shard's wall time (workflow/rules/common.smk,
# shard_runtime), whichever comes first.
slurm-array-jobs: shard

# For rules without resources of their own (the solve rules have theirs from the config).
default-resources:
  mem_mb: 2000
  runtime: 30             # minutes
  ?if os.environ.get("SBATCH_ACCOUNT"):
    slurm_account: ?os.environ["SBATCH_ACCOUNT"]
  ?if os.environ.get("SBATCH_PARTITION"):
    slurm_partition: ?os.environ["SBATCH_PARTITION"]
