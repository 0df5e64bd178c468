"""Rules animate_reference and animate_medoid: a landing as an animated stick figure (GIF/MP4).

Thin: unpacks the snakemake object and calls skiacl.jobs.animation."""
# ruff: noqa: F821  (snakemake is injected by Snakemake)
from skiacl.jobs.environment import job_environment

with job_environment(snakemake.log[0], snakemake.threads) as log:
    from skiacl.jobs.animation import run_animation

    a = snakemake.params.animation
    run_animation(snakemake.output.animation, snakemake.params.source, snakemake.input.recording,
                  snakemake.output.caption, snakemake.params.model,
                  reference_h5=snakemake.input.get("reference"), landings_h5=snakemake.input.get("landings"),
                  medoids_json=snakemake.input.get("medoids"), acl_threshold_n=snakemake.params.threshold,
                  fps=a["fps"], duration=a["duration_s"], force_scale=a["force_scale_m_per_kn"],
                  dpi=a["dpi"], html=snakemake.output.html, log=log)
