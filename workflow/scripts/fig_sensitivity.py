"""Rule fig_sensitivity: tornado chart from bench/results/sensitivity.json.

Thin: unpacks the snakemake object and calls skiacl.jobs.coherence."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.coherence import run_fig_sensitivity

    run_fig_sensitivity(snakemake.input.json, snakemake.output.pdf, snakemake.output.caption,
                        synthetic=bool(snakemake.params.synthetic), dpi=int(snakemake.params.dpi),
                        log=log)
