"""Rule export_medoids: the medoid landing of each group as OpenSim .sto/.mot files.

Thin: unpacks the snakemake object and calls skiacl.jobs.export."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.export import run_export_medoids

    preset = snakemake.params.mot_preset
    run_export_medoids(snakemake.output[0], snakemake.input.landings, snakemake.input.classification,
                       recording_json=snakemake.input.recording,
                       mot_preset=None if preset == "none" else preset, log=log)
