"""Rule fig_model: Figure 1, the skier model.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_model

    run_fig_model(snakemake.input.recording, snakemake.input.validated, snakemake.output.pdf,
                  snakemake.output.caption, snakemake.params.cfg, dpi=snakemake.params.dpi,
                  left_offset=snakemake.params.left_offset, log=log)
