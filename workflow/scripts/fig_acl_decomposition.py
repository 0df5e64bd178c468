"""Rule fig_acl_decomposition: every term of the ACL model over time.

Thin: unpacks the snakemake object and calls skiacl.jobs.coherence."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.coherence import run_fig_acl_decomposition

    run_fig_acl_decomposition(snakemake.input.reference, snakemake.input.landings,
                              snakemake.input.medoids, snakemake.input.recording, snakemake.output.pdf,
                              snakemake.output.caption, snakemake.params.cfg,
                              acl_threshold_n=float(snakemake.params.threshold),
                              dpi=int(snakemake.params.dpi), log=log)
