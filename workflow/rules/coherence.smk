# Why the unperturbed landings are (or are not) injury prone: OP_ref and OP_per(0) side by side
# (skiacl.study.coherence) and the ACL-force decomposition figure (skiacl.figures.acl).


rule coherence:
    """OP_ref vs OP_per(0): touchdown, landing height, IGC posture, peak ACL and its terms, J2."""
    input:
        reference=referenced("reference.h5"),
        recording="results/{variant}/recording.json",
    output:
        json=report(
            "results/{variant}/coherence.json",
            caption="../report/coherence.rst",
            category="Study {variant}",
            subcategory="Coherence",
        ),
    params:
        cfg=reference_params,
        threshold=study_value("threshold"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/coherence.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/coherence.py"


rule fig_acl_decomposition:
    """Every term of the ACL model over time: OP_ref, OP_per(0) and both medoid landings."""
    input:
        reference=referenced("reference.h5"),
        landings=merged("landings.h5"),
        medoids="results/{variant}/medoids.json",
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig_acl_decomposition.pdf",
        png=report(
            "results/{variant}/figures/fig_acl_decomposition.png",
            caption="../report/fig_acl_decomposition.rst",
            category="Study {variant}",
            subcategory="Coherence",
        ),
        caption="results/{variant}/figures/fig_acl_decomposition.caption.txt",
    params:
        cfg=reference_params,
        threshold=study_value("threshold"),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig_acl_decomposition.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_acl_decomposition.py"


rule fig_sensitivity:
    """Tornado chart of OP_per(0)'s peak ACL force over the [estimate] parameter ranges, drawn from
    bench/results/sensitivity.json (bench/sensitivity.py; it is measured on the default config,
    so the report shows it once, not per variant)."""
    input:
        json="bench/results/sensitivity.json",
    output:
        pdf="results/sensitivity/fig_sensitivity.pdf",
        png=report(
            "results/sensitivity/fig_sensitivity.png",
            caption="../report/fig_sensitivity.rst",
            category="Sensitivity",
        ),
        caption="results/sensitivity/fig_sensitivity.caption.txt",
    params:
        dpi=lambda w: config["figures"]["dpi"],
        synthetic=SYNTHETIC,
    log:
        "results/sensitivity/logs/fig_sensitivity.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_sensitivity.py"
