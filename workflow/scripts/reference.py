"""Rule reference: solve OP_ref and save it (HDF5) with a JSON summary.

Thin: unpacks the snakemake object and calls skiacl.jobs.reference."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

# one thread per process (OP_ref's solves are serial); the rule's threads are the processes that
# solve OP_per(0)'s starts at once
with job_environment(snakemake.log[0], 1) as log:
    from skiacl.jobs.reference import run_reference

    run_reference(snakemake.output.h5, snakemake.output.json, snakemake.input.summary,
                  snakemake.input.recording, snakemake.params.cfg, allow_failed=bool(snakemake.params.allow_failed),
                  extra_provenance={"variant": snakemake.wildcards.variant, "rule": snakemake.rule},
                  workers=snakemake.threads, log=log)
