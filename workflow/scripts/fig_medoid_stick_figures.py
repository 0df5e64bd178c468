"""Rule fig_medoid_stick_figures: Figure 3c/d, each group's medoid landing at IGC as a stick figure.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_medoid_stick_figures

    run_fig_medoid_stick_figures(snakemake.input.medoids, snakemake.input.landings,
                                 snakemake.input.recording, snakemake.output.pdf, snakemake.output.caption,
                                 snakemake.params.model, dpi=snakemake.params.dpi, log=log)
