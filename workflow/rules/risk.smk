# Beyond the paper: which perturbations raise the risk (per variant), and the paired comparison
# of the sweep's variants with base (skiacl.jobs.risk).


rule risk_model:
    """Logistic risk model of the class over the seven perturbation components, odds ratios per SD
    and likelihood-ratio tests, cross-validated AUC against boosted trees; map and curves."""
    input:
        classification="results/{variant}/classification.csv",
        summary="results/{variant}/summary.json",
        recording="results/{variant}/recording.json",
    output:
        json="results/{variant}/risk.json",
        table_csv=report(
            "results/{variant}/tables/risk.csv",
            caption="../report/risk_table.rst",
            category="Study {variant}",
            subcategory="Beyond the paper",
        ),
        table_md="results/{variant}/tables/risk.md",
        pdf="results/{variant}/figures/fig_risk.pdf",
        png=report(
            "results/{variant}/figures/fig_risk.png",
            caption="../report/fig_risk.rst",
            category="Study {variant}",
            subcategory="Beyond the paper",
        ),
        caption="results/{variant}/figures/fig_risk.caption.txt",
    params:
        confidence=study_value("confidence"),
        seed=study_value("seed"),
        settings=lambda w: canonical(vcfg(w)["study"]["risk"]),
        dpi=figure_value("dpi"),
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/risk_model.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/risk_model.py"


rule compare_variants:
    """Each sweep variant against base, landing by landing: discordant landings and McNemar's
    exact test, the fraction difference (Newcombe paired), Wilcoxon and Hodges-Lehmann on the
    peaks, each against the noise-floor variant's changes."""
    input:
        classifications=expand("results/{variant}/classification.csv", variant=list(VARIANTS)),
        summaries=expand("results/{variant}/summary.json", variant=list(VARIANTS)),
        recording="results/base/recording.json",
    output:
        json="results/sweep/paired.json",
        table_csv=report("results/sweep/paired.csv", caption="../report/paired_table.rst", category="Sweep"),
        table_md="results/sweep/paired.md",
        pdf="results/sweep/fig_paired.pdf",
        png=report("results/sweep/fig_paired.png", caption="../report/fig_paired.rst", category="Sweep"),
        caption="results/sweep/fig_paired.caption.txt",
    params:
        variants=list(VARIANTS),
        thresholds={v: VARIANTS[v]["study"]["threshold"] for v in VARIANTS},
        noise_floor=NOISE_FLOOR,
        confidence=config["study"]["confidence"],
        dpi=config["figures"]["dpi"],
        synthetic=SYNTHETIC,
    log:
        "results/sweep/logs/compare_variants.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/compare_variants.py"
