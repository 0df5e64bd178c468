"""Rule op_per_0: OP_per(0), the unperturbed landing, refined through every level (JSON).

Thin: unpacks the snakemake object and calls skiacl.jobs.reference."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.reference import run_op_per_0

    run_op_per_0(snakemake.input.reference, snakemake.output[0], snakemake.params.cfg,
                 extra_provenance={"variant": snakemake.wildcards.variant, "rule": snakemake.rule}, log=log)
