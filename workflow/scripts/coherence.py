"""Rule coherence: OP_ref and OP_per(0) side by side (JSON).

Thin: unpacks the snakemake object and calls skiacl.jobs.coherence."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.coherence import run_coherence

    run_coherence(snakemake.input.reference, snakemake.input.recording, snakemake.output.json,
                  snakemake.params.cfg, acl_threshold_n=float(snakemake.params.threshold), log=log)
