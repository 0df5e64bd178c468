# The paper's figures, from the merged results only (nothing here re-solves anything).


rule fig_model:
    """Figure 1: the skier model at the recording's posture at touchdown."""
    input:
        validated="results/{variant}/recording.h5",
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig1_model.pdf",
        png=report(
            "results/{variant}/figures/fig1_model.png",
            caption="../report/fig1_model.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/fig1_model.caption.txt",
    params:
        cfg=reference_params,
        dpi=figure_value("dpi"),
        left_offset=figure_value("model_left_offset"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig1_model.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_model.py"


rule fig_peak_histograms:
    """Figure 2: histograms of the peak ACL force per knee."""
    input:
        classification="results/{variant}/classification.csv",
        summary="results/{variant}/summary.json",
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig2_peak_histograms.pdf",
        png=report(
            "results/{variant}/figures/fig2_peak_histograms.png",
            caption="../report/fig2_peak_histograms.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/fig2_peak_histograms.caption.txt",
    params:
        threshold=study_value("threshold"),
        bins=figure_value("histogram_bins"),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig2_peak_histograms.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_peak_histograms.py"


rule fig_posture_boxplots:
    """Figure 3a/b: posture at IGC, injury-prone vs non-injury-prone (box plots)."""
    input:
        classification="results/{variant}/classification.csv",
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig3ab_posture_boxplots.pdf",
        png=report(
            "results/{variant}/figures/fig3ab_posture_boxplots.png",
            caption="../report/fig3ab_posture_boxplots.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/fig3ab_posture_boxplots.caption.txt",
    params:
        threshold=study_value("threshold"),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig3ab_posture_boxplots.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_posture_boxplots.py"


rule fig_medoid_stick_figures:
    """Figure 3c/d: each group's medoid landing at IGC, drawn from its solved state."""
    input:
        medoids="results/{variant}/medoids.json",
        landings=merged("landings.h5"),
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig3cd_medoid_stick_figures.pdf",
        png=report(
            "results/{variant}/figures/fig3cd_medoid_stick_figures.png",
            caption="../report/fig3cd_medoid_stick_figures.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/fig3cd_medoid_stick_figures.caption.txt",
    params:
        model=model_params,
        medoids=medoid_indices,
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig3cd_medoid_stick_figures.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_medoid_stick_figures.py"


rule fig_reference_acl:
    """The reference landing's ACL force over time, initial ground contact marked."""
    input:
        reference=referenced("reference.h5"),
        summary=referenced("reference.json"),
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/reference_acl.pdf",
        png=report(
            "results/{variant}/figures/reference_acl.png",
            caption="../report/reference_acl.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/reference_acl.caption.txt",
    params:
        threshold=study_value("threshold"),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/reference_acl.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_reference_acl.py"


rule fig_convergence:
    """Monte Carlo convergence: running injury-prone fraction with its interval and numerical bounds vs landings."""
    input:
        classification="results/{variant}/classification.csv",
        summary="results/{variant}/summary.json",
        recording="results/{variant}/recording.json",
    output:
        pdf="results/{variant}/figures/fig_mc_convergence.pdf",
        png=report(
            "results/{variant}/figures/fig_mc_convergence.png",
            caption="../report/fig_convergence.rst",
            category="Study {variant}",
            subcategory="Figures",
        ),
        caption="results/{variant}/figures/fig_mc_convergence.caption.txt",
    params:
        confidence=study_value("confidence"),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/fig_mc_convergence.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/fig_convergence.py"
