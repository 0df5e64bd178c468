"""Rule fig_peak_histograms: Figure 2, histograms of the peak ACL forces.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_peak_histograms

    run_fig_peak_histograms(snakemake.input.classification, snakemake.input.summary,
                            snakemake.input.recording, snakemake.output.pdf, snakemake.output.caption,
                            acl_threshold_n=snakemake.params.threshold, bins=snakemake.params.bins,
                            dpi=snakemake.params.dpi, log=log)
