"""Rule compare_variants: each sweep variant against base, landing by landing; paired.json, its table and its figure.

Thin: unpacks the snakemake object and calls skiacl.jobs.risk."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.risk import run_compare_variants

    p = snakemake.params
    run_compare_variants(list(snakemake.input.classifications), p.variants, p.thresholds, snakemake.input.recording,
                         snakemake.output.json, snakemake.output.pdf, snakemake.output.caption,
                         noise_floor=p.noise_floor, confidence=p.confidence, dpi=p.dpi, log=log,
                         out_csv=snakemake.output.table_csv, out_md=snakemake.output.table_md,
                         summary_jsons=list(snakemake.input.summaries))
