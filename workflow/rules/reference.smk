# Step 1 of the study: the recorded landing and OP_ref (docs/method/study.md, Step 1).


rule recording:
    """Validate the configured recording, write it as validated (internal units; what the later
    jobs read) and summarise it (rate, duration, touchdown, synthetic)."""
    input:
        recording_files,
    output:
        json="results/{variant}/recording.json",
        h5="results/{variant}/recording.h5",
    params:
        cfg=reference_params,
    log:
        "results/{variant}/logs/recording.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/recording.py"


rule reference:
    """Solve OP_ref (tracking of the recording) and save it with touchdown, IGC and t1."""
    input:
        recording="results/{variant}/recording.h5",
        summary="results/{variant}/recording.json",
    output:
        h5="results/{variant}/reference.h5",
        json="results/{variant}/reference.json",
    params:
        cfg=reference_params,
        allow_failed=study_value("allow_failed_reference"),
    # OP_per(0)'s starts (ocp.base_starts) in two processes at once; OP_ref itself is serial, and
    # every other solve job waits for this one, so the second core would be idle
    threads: 2
    resources:
        mem_mb=lambda w, attempt: vcfg(w)["resources"]["reference"]["mem_mb"] * attempt,
        runtime=lambda w, attempt: vcfg(w)["resources"]["reference"]["runtime"] * attempt,
    log:
        "results/{variant}/logs/reference.log",
    benchmark:
        "results/{variant}/benchmarks/reference.tsv"
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/reference.py"


rule op_per_0:
    """OP_per(0), the unperturbed landing, refined like a landing through every level: its peaks
    with their error bar (op_per_0.json). Beside the shards, not in the reference job they wait for."""
    input:
        reference="results/{variant}/reference.h5",
    output:
        "results/{variant}/op_per_0.json",
    params:
        cfg=reference_params,
    threads: 1
    resources:
        mem_mb=lambda w, attempt: vcfg(w)["resources"]["reference"]["mem_mb"] * attempt,
        runtime=lambda w, attempt: vcfg(w)["resources"]["reference"]["runtime"] * attempt,
    log:
        "results/{variant}/logs/op_per_0.log",
    benchmark:
        "results/{variant}/benchmarks/op_per_0.tsv"
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/op_per_0.py"
