"""Rule perturbations: the perturbation of every landing (CSV), one stream per global index.

Thin: unpacks the snakemake object and calls skiacl.jobs.montecarlo."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.montecarlo import run_perturbations

    run_perturbations(snakemake.output[0], n=snakemake.params.n, seed=snakemake.params.seed,
                      sd_deg=snakemake.params.sd_deg, log=log)
