"""Rule fig_reference_acl: the reference landing's ACL forces over time.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_reference_acl

    run_fig_reference_acl(snakemake.input.reference, snakemake.input.summary, snakemake.input.recording,
                          snakemake.output.pdf, snakemake.output.caption,
                          acl_threshold_n=snakemake.params.threshold, dpi=snakemake.params.dpi, log=log)
