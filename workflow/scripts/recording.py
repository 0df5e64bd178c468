"""Rule recording: validate the configured recording; write it as validated (HDF5) and its JSON summary.

Thin: unpacks the snakemake object and calls skiacl.jobs.reference."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.reference import run_recording

    run_recording(snakemake.output.json, snakemake.output.h5, snakemake.params.cfg, log=log)
