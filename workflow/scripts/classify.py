"""Rule classify: injury-prone classification (CSV) and the study's counts (JSON).

Thin: unpacks the snakemake object and calls skiacl.jobs.analysis."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.analysis import run_classify

    run_classify(snakemake.input.landings, snakemake.input.reference, snakemake.output.csv,
                 snakemake.output.json, acl_threshold_n=snakemake.params.threshold,
                 confidence=snakemake.params.confidence, variant=snakemake.wildcards.variant,
                 solve_source=snakemake.params.source, log=log)
