"""Rule reference: solve OP_ref and save it (HDF5) with a JSON summary.

Thin: unpacks the snakemake object and calls skiacl.jobs.reference."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.reference import run_reference

    run_reference(snakemake.output.h5, snakemake.output.json, snakemake.input.summary,
                  snakemake.input.recording, snakemake.params.cfg, allow_failed=bool(snakemake.params.allow_failed),
                  extra_provenance={"variant": snakemake.wildcards.variant, "rule": snakemake.rule},
                  log=log)
