# Landings you can watch: the reference and each group's medoid landing as animated stick figures
# (skiacl.figures.animate; rule bodies in skiacl.jobs.animation; GIF through Pillow, MP4 where
# ffmpeg is installed: figures.animation.format).
# The report shows each as a self-contained HTML page (animation above its caption): its viewer
# displays PNG, JPEG and SVG images only, but HTML pages in place.


rule animate_reference:
    """The reference landing (OP_ref), or OP_per(0) stored with it, as an animation."""
    input:
        reference=referenced("reference.h5"),
        recording="results/{variant}/recording.json",
    output:
        animation="results/{variant}/animations/{source}.{ext}",
        html=report(
            "results/{variant}/animations/{source}.{ext}.html",
            caption="../report/animation.rst",
            category="Study {variant}",
            subcategory="Animations",
        ),
        caption="results/{variant}/animations/{source}.{ext}.caption.txt",
    wildcard_constraints:
        source="reference|op_per_0",
        ext="gif|mp4",
    params:
        source=lambda w: w.source,
        model=model_params,
        threshold=study_value("threshold"),
        animation=animation_params,
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/animate_{source}_{ext}.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/animate.py"


rule animate_medoid:
    """A group's medoid landing (checkpoint medoids) as an animation."""
    input:
        medoids="results/{variant}/medoids.json",
        landings=merged("landings.h5"),
        recording="results/{variant}/recording.json",
    output:
        animation="results/{variant}/animations/{source}.{ext}",
        html=report(
            "results/{variant}/animations/{source}.{ext}.html",
            caption="../report/animation.rst",
            category="Study {variant}",
            subcategory="Animations",
        ),
        caption="results/{variant}/animations/{source}.{ext}.caption.txt",
    wildcard_constraints:
        source="medoid_injury_prone|medoid_non_injury_prone",
        ext="gif|mp4",
    params:
        source=lambda w: w.source,
        medoids=medoid_indices,
        model=model_params,
        threshold=study_value("threshold"),
        animation=animation_params,
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/animate_{source}_{ext}.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/animate.py"
