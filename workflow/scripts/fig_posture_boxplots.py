"""Rule fig_posture_boxplots: Figure 3a/b, posture at IGC per group.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_posture_boxplots

    run_fig_posture_boxplots(snakemake.input.classification, snakemake.input.recording,
                             snakemake.output.pdf, snakemake.output.caption,
                             acl_threshold_n=snakemake.params.threshold, dpi=snakemake.params.dpi, log=log)
