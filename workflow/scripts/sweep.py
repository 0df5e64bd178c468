"""Rule sweep: the injury-prone fraction across the sweep's variants (table and figure).

Thin: unpacks the snakemake object and calls skiacl.jobs.sweep."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.sweep import run_sweep

    run_sweep(list(snakemake.input.summaries), snakemake.params.variants, snakemake.params.descriptions,
              snakemake.input.recording, snakemake.output.csv, snakemake.output.md, snakemake.output.pdf,
              snakemake.output.caption, dpi=snakemake.params.dpi, log=log)
