# Step 2 of the study: perturbations and the sharded OP_per solves (docs/method/study.md, Step 2).


rule perturbations:
    """Draw every landing's perturbation from its own stream, SeedSequence(seed, spawn_key=(i,))."""
    output:
        "results/{variant}/perturbations.csv",
    params:
        n=study_value("n"),
        seed=study_value("seed"),
        sd_deg=lambda w: canonical(vcfg(w)["study"]["sd_deg"]),
        skiacl_version=SKIACL_VERSION,
    log:
        "results/{variant}/logs/perturbations.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/perturbations.py"


rule shard:
    """Solve OP_per for the landings of shard k, [k*size, min(n, (k+1)*size)), one HDF5 file;
    every landing checkpointed as it is solved (shard_k.partial/), so that an interrupted job,
    run again, solves only the landings it had not finished."""
    input:
        reference=referenced("reference.h5"),
        perturbations="results/{variant}/perturbations.csv",
    output:
        "results/{variant}/shards/shard_{k}.h5",
    params:
        cfg=shard_params,
        index_range=shard_range,
        # each landing stored as soon as it is solved; a rerun after a crash solves only the rest
        checkpoint_dir=lambda w: f"results/{w.variant}/shards/shard_{w.k}.partial",
    threads: 1
    # scheduled before the light figure, coherence and animation jobs that become ready with the
    # reference, so that all shards are handed to the executor together (one SLURM array job)
    priority: 10
    resources:
        mem_mb=lambda w, attempt: vcfg(w)["resources"]["shard"]["mem_mb"] * attempt,
        runtime=shard_runtime,
    log:
        "results/{variant}/logs/shard_{k}.log",
    benchmark:
        "results/{variant}/benchmarks/shard_{k}.tsv"
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/shard.py"


rule certify:
    """Shard k's landings whose class the choice of optimum could change (deciding peak in the
    study.certify band, or numerically uncertain) solved again from the audit's starts; the
    lowest-J2 solution stored. Only when study.certify is enabled; the solves are reused across
    variants that differ only in the threshold or the certification."""
    input:
        shard=solved("shards/shard_{k}.h5"),
        reference=referenced("reference.h5"),
        perturbations=solved("perturbations.csv"),
    output:
        "results/{variant}/certified/shard_{k}.h5",
    params:
        cfg=shard_params,
        certify=certify_params,
        # the shard with the landings certified so far; a rerun after a crash certifies only the rest
        checkpoint=lambda w: f"results/{w.variant}/certified/shard_{w.k}.checkpoint.h5",
    threads: 1
    priority: 10
    resources:
        mem_mb=lambda w, attempt: vcfg(w)["resources"]["shard"]["mem_mb"] * attempt,
        # worst case: every landing of the shard certified, each solved from two starts
        runtime=lambda w, attempt: 2 * shard_runtime(w, attempt),
    log:
        "results/{variant}/logs/certify_{k}.log",
    benchmark:
        "results/{variant}/benchmarks/certify_{k}.tsv"
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/certify.py"


rule merge:
    """One results file with every landing; checks config hash, index ranges and mesh."""
    input:
        shard_files,
    output:
        "results/{variant}/landings.h5",
    params:
        config_hash=shard_hash,
        n=study_value("n"),
    log:
        "results/{variant}/logs/merge.log",
    conda:
        "../envs/skiacl.yaml"
    script:
        "../scripts/merge.py"
