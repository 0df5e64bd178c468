"""Rule fig_convergence: the running injury-prone fraction against the number of landings.

Thin: unpacks the snakemake object and calls skiacl.jobs.figures."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.figures import run_fig_convergence

    run_fig_convergence(snakemake.input.classification, snakemake.input.recording,
                        snakemake.output.pdf, snakemake.output.caption,
                        confidence=snakemake.params.confidence, summary_json=snakemake.input.summary,
                        dpi=snakemake.params.dpi, log=log)
