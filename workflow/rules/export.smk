# Solved landings out of skiacl: the medoid landing of each group as OpenSim files
# (skiacl.study.export: .sto with Moco-style path columns in radians, .mot in degrees under the
# preset's names, each with a JSON side-car). Targets: results/<variant>/export/medoids (rule all).


rule export_medoids:
    """Each group's medoid landing (skiacl.study.medoid) as .sto/.mot with side-cars and index.json."""
    input:
        landings=merged("landings.h5"),
        classification="results/{variant}/classification.csv",
        recording="results/{variant}/recording.json",
    output:
        directory("results/{variant}/export/medoids"),
    params:
        mot_preset=lambda w: vcfg(w)["export"]["mot_preset"],
        model=model_params,
    log:
        "results/{variant}/logs/export_medoids.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/export_medoids.py"
