# Steps 3 and 4 of the study: classification and statistics (docs/method/study.md, Steps 3-4).


rule classify:
    """Peak ACL per knee, injury prone above the threshold; counts with a 95 % interval."""
    input:
        landings=merged("landings.h5"),
        reference=referenced("reference.json"),
    output:
        csv="results/{variant}/classification.csv",
        json=report(
            "results/{variant}/summary.json",
            caption="../report/summary.rst",
            category="Study {variant}",
            subcategory="Summary",
        ),
    params:
        threshold=study_value("threshold"),
        confidence=study_value("confidence"),
        source=lambda w: LANDINGS_SOURCE[w.variant],
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/classify.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/classify.py"


rule statistics:
    """Posture at IGC: Table 1 (Mann-Whitney U) and Table 2 (Spearman), CSV/Markdown/LaTeX."""
    input:
        classification="results/{variant}/classification.csv",
        recording="results/{variant}/recording.json",
    output:
        table1=report(
            "results/{variant}/tables/table1.csv",
            caption="../report/table1.rst",
            category="Study {variant}",
            subcategory="Tables",
        ),
        table2=report(
            "results/{variant}/tables/table2.csv",
            caption="../report/table2.rst",
            category="Study {variant}",
            subcategory="Tables",
        ),
        other=multiext("results/{variant}/tables/table", "1.md", "1.tex", "2.md", "2.tex"),
    params:
        digits=lambda w: vcfg(w)["tables"]["digits"],
        synthetic=SYNTHETIC,
    log:
        "results/{variant}/logs/statistics.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/statistics.py"


checkpoint medoids:
    """Each group's medoid landing: the included landing nearest the group's median IGC posture in
    SD units (skiacl.study.medoid). A checkpoint, so that the captions of Fig. 3c/d and of the
    animations can name the landings (common.smk, medoid_indices)."""
    input:
        classification="results/{variant}/classification.csv",
    output:
        json="results/{variant}/medoids.json",
    log:
        "results/{variant}/logs/medoids.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/medoids.py"
