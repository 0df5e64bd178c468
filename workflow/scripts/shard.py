"""Rule shard: build OP_per once, solve the shard's landings, write one HDF5 shard.

Thin: unpacks the snakemake object and calls skiacl.jobs.montecarlo."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.montecarlo import run_shard

    start, stop = snakemake.params.index_range
    run_shard(snakemake.output[0], snakemake.input.reference, snakemake.input.perturbations,
              snakemake.params.cfg, start=start, stop=stop, checkpoint_dir=snakemake.params.checkpoint_dir,
              extra_provenance={"variant": snakemake.wildcards.variant, "shard": int(snakemake.wildcards.k),
                                "rule": snakemake.rule},
              log=log)
