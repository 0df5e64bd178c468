"""Rule statistics: Table 1 (Mann-Whitney U) and Table 2 (Spearman) as CSV, Markdown, LaTeX.

Thin: unpacks the snakemake object and calls skiacl.jobs.analysis."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.analysis import run_statistics

    from pathlib import Path

    run_statistics(snakemake.input.classification, snakemake.input.recording,
                   Path(snakemake.output.table1).parent, digits=snakemake.params.digits, log=log)
