"""Rule merge: merge the shards into one results file (config hash and index ranges checked).

Thin: unpacks the snakemake object and calls skiacl.jobs.montecarlo."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.montecarlo import run_merge

    run_merge(list(snakemake.input), snakemake.output[0], expected_config_hash=snakemake.params.config_hash,
              n=snakemake.params.n, log=log)
