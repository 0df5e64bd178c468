"""Checkpoint medoids: each group's medoid landing (nearest the group's median IGC posture).

Thin: unpacks the snakemake object and calls skiacl.jobs.analysis."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.analysis import run_medoids

    run_medoids(snakemake.input.classification, snakemake.output.json, log=log)
