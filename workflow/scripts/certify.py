"""Rule certify: the shard's landings near the threshold solved again from the audit's starts;
the lowest-J2 solution stored (one HDF5 file, the shard's layout).

Thin: unpacks the snakemake object and calls skiacl.jobs.montecarlo."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.montecarlo import run_certify

    run_certify(snakemake.input.shard, snakemake.output[0], snakemake.input.reference,
                snakemake.input.perturbations, snakemake.params.cfg, snakemake.params.certify["certify"],
                extra_provenance={"variant": snakemake.wildcards.variant, "shard": int(snakemake.wildcards.k),
                                  "rule": snakemake.rule},
                checkpoint=snakemake.params.checkpoint, log=log)
