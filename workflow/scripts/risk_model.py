"""Rule risk_model: the risk model over the perturbation of one variant, risk.json, its tables and its figure.

Thin: unpacks the snakemake object and calls skiacl.jobs.risk."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.risk import run_risk_model

    run_risk_model(snakemake.input.classification, snakemake.input.recording, snakemake.output.json,
                   snakemake.output.pdf, snakemake.output.caption, confidence=snakemake.params.confidence,
                   seed=snakemake.params.seed, settings=snakemake.params.settings,
                   dpi=snakemake.params.dpi, log=log,
                   out_csv=snakemake.output.table_csv, out_md=snakemake.output.table_md,
                   summary_json=snakemake.input.summary)
