# Shared imports, config validation, study variants and input/params functions; included first
# by the Snakefile. Nothing here imports casadi or matplotlib, so parsing stays fast.
import os
from pathlib import Path

from snakemake.utils import validate

import skiacl
from skiacl import variants
from skiacl.config import canonical, check_study_values, validate_against_schema, validate_config_files


SCHEMA = "../../config/schema/config.schema.yaml"  # relative to this file

# 0. Each config file on its own (config/config.yaml and every --configfile), so that a problem
#    names the file that holds it ("config/mine.yaml: study.n = 0: expected a number >= 1").
# 1. The merged config (with any --config overrides): every problem at once, one line each,
#    naming the dotted key. 2. Snakemake's validate fills the schema's defaults in.
validate_config_files(workflow.configfiles, workflow.source_path(SCHEMA))
validate_against_schema(config, workflow.source_path(SCHEMA), "config")
# values a schema cannot refuse: NaN/inf anywhere, IPOPT options IPOPT does not know or refuses,
# linear solvers this IPOPT lacks (IPOPT is asked; nothing is solved), and contradictory keys of
# the base and of each sweep variant (e.g. more shard jobs than the DAG can plan), naming the file
# (files in order of precedence: the Snakefile's configfile:, then each --configfile; --config last)
_CLI_CONFIGFILES = list(workflow.overwrite_configfiles or ())
check_study_values(config, "config", files=[f for f in workflow.configfiles if f not in _CLI_CONFIGFILES]
                   + _CLI_CONFIGFILES, schema=workflow.source_path(SCHEMA))
validate(config, SCHEMA)

# the environment every job starts with (resources.environment; C-library tunables must be set
# before a process starts, so here and not in the jobs): the shell's own values win
for _var, _value in config["resources"]["environment"].items():
    os.environ.setdefault(_var, str(_value))

# Study variants: "base" plus one per sweep entry (base deep-merged with its overrides). Each
# merged config is validated as a whole, so a bad override fails here, before any solve.
VARIANTS = variants.variant_configs(config)
for _name, _cfg in VARIANTS.items():
    if _name != "base":
        validate_against_schema({k: v for k, v in _cfg.items() if k != "variant_description"},
                                workflow.source_path(SCHEMA), f"config (sweep variant {_name!r})")

# The model parameter file is validated once per variant, when the workflow is parsed: a bad value
# stops `snakemake -n` with a message naming the file and the key. Its hash (after the overrides)
# and the package version go into the params of the rules that use the model, so changing either
# reruns exactly those rules.
SKIACL_VERSION = skiacl.__version__
MODEL_HASHES = {_name: variants.model_hash(_cfg) for _name, _cfg in VARIANTS.items()}

# Every variant's recording is validated now, with the checks of its recording job, so that a bad
# file stops the workflow (even `snakemake -n`) before any job runs, naming the config key, the
# file, the column and the row. (numpy and pandas, which the loader needs, Snakemake imports anyway.)
variants.check_recordings(VARIANTS)

# Report captions say SYNTHETIC when the recording's side-car says so (the recording rule
# validates the recording itself; this only reads the flag).
# the captions say SYNTHETIC when any variant's recording is (a sweep variant may use another recording)
SYNTHETIC = any(variants.recording_is_synthetic(v["recording"]["path"]) for v in VARIANTS.values())

SWEEP = [name for name in VARIANTS if name != "base"]
# The sweep variant that differs from base only in a solver option that must not change the answer
# (sweep.<name>.noise_floor): the numerical noise floor of every paired comparison (rule
# compare_variants); at most one.
NOISE_FLOOR = variants.noise_floor_variant(config)


# Which variant's results each variant reuses (skiacl.variants.solve_sources, also used by
# `skiacl solve-landing`): SOLVE_SOURCE[v] the variant whose results/<v>/shards/ it uses (same OP_per
# solves), LANDINGS_SOURCE[v] the one whose landings.h5 it analyses (same solves and certification),
# REF_SOURCE[v] the one whose OP_ref it uses. CERTIFY[v]: its certify job's params (None: off).
SOURCES = variants.all_solve_sources(VARIANTS, model_hashes=MODEL_HASHES, version=SKIACL_VERSION)
SOLVE_SOURCE = {v: s["solves"] for v, s in SOURCES.items()}
LANDINGS_SOURCE = {v: s["landings"] for v, s in SOURCES.items()}
REF_SOURCE = {v: s["reference"] for v, s in SOURCES.items()}
CERTIFY = {v: s["certify"] for v, s in SOURCES.items()}


wildcard_constraints:
    variant="[A-Za-z][A-Za-z0-9_-]*",
    k="[0-9]+",


def vcfg(wildcards):
    """The merged config of the job's variant."""
    return VARIANTS[wildcards.variant]


def reference_params(wildcards):
    """Config subset of the recording and OP_ref (plus the model hash and the package version)."""
    return variants.reference_config(vcfg(wildcards), MODEL_HASHES[wildcards.variant], SKIACL_VERSION)


def shard_params(wildcards):
    """Config subset of the OP_per solves: reference_params plus study n, seed, sd_deg."""
    return variants.shard_config(vcfg(wildcards), MODEL_HASHES[wildcards.variant], SKIACL_VERSION)


def recording_files(wildcards):
    """The recording and, if present, its JSON side-car (both are inputs of the recording rules)."""
    path = Path(vcfg(wildcards)["recording"]["path"])
    side = path.with_suffix(".json")
    return [str(path)] + ([str(side)] if side.exists() and side != path else [])


def shard_hash(wildcards):
    """config_hash of shard_params: the hash the merge checks every shard against."""
    return SOURCES[wildcards.variant]["shard_hash"]


def model_params(wildcards):
    """What the figure rules need to build the model (stick figures)."""
    c = vcfg(wildcards)
    return canonical({"model_parameters": c["model_parameters"],
                      "model_overrides": c["model_overrides"],
                      "model_hash": MODEL_HASHES[wildcards.variant],
                      "skiacl_version": SKIACL_VERSION})


_RANGES = {}


def ranges(variant):
    """The variant's shard index ranges, computed once (every shard job asks for them twice)."""
    if variant not in _RANGES:
        s = VARIANTS[variant]["study"]
        _RANGES[variant] = variants.shard_ranges(s["n"], s["shard_size"])
    return _RANGES[variant]


def shard_range(wildcards):
    """[start, stop) of shard k: [k*size, min(n, (k+1)*size))."""
    r = ranges(wildcards.variant)
    k = int(wildcards.k)
    if k >= len(r):
        raise ValueError(f"variant {wildcards.variant}: no shard {k} (the study has {len(r)} shards)")
    return list(r[k])


def shard_files(wildcards):
    """The merge's inputs: the variant's certified shards (certification on), else the shards of
    its solve source."""
    return variants.final_shard_paths(wildcards.variant, VARIANTS[wildcards.variant], SOURCES)


def certify_params(wildcards):
    """study.certify with the threshold, and the hash of the solves it certifies."""
    return CERTIFY[wildcards.variant]


def study_value(key):
    return lambda wildcards: vcfg(wildcards)["study"][key]


def figure_value(key):
    return lambda wildcards: vcfg(wildcards)["figures"][key]


def animation_params(wildcards):
    """The animation settings (figures.animation) of the job's variant."""
    return canonical(vcfg(wildcards)["figures"]["animation"])


def medoid_indices(wildcards):
    """{group: {index, n_candidates}} from results/<variant>/medoids.json, once the medoids
    checkpoint has run: the landing numbers the captions of Fig. 3c/d and the animations name."""
    import json

    path = checkpoints.medoids.get(variant=wildcards.variant).output.json
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    return {g: {"index": m["index"], "n_candidates": m["n_candidates"]} for g, m in sorted(data.items())}


def shard_runtime(wildcards, attempt=1):
    """Minutes: base + per-landing estimate times the landings of the study's LARGEST shard (times
    the attempt: a retried job, e.g. after a time-out on a slow node, asks for more). Every shard
    asks the same, because a SLURM array job (profiles/slurm) gives all its tasks the request of
    whichever shard the executor lists first, which may be the last, smallest one."""
    res = vcfg(wildcards)["resources"]["shard"]
    largest = max(stop - start for start, stop in ranges(wildcards.variant))
    return int(res["runtime"] + res["runtime_per_landing"] * largest + 0.5) * attempt


# On a cluster executor (profiles/slurm) only the solves are submitted as jobs; these rules take
# seconds and run on the submitting host (local runs are unaffected).
localrules:
    recording,
    perturbations,
    merge,
    classify,
    statistics,
    fig_model,
    fig_peak_histograms,
    fig_posture_boxplots,
    fig_medoid_stick_figures,
    fig_reference_acl,
    fig_convergence,
    medoids,
    animate_reference,
    animate_medoid,
    coherence,
    fig_acl_decomposition,
    fig_sensitivity,
    export_medoids,
    sweep,
    risk_model,
    compare_variants,


FIGURES = ["fig1_model", "fig2_peak_histograms", "fig3ab_posture_boxplots", "fig3cd_medoid_stick_figures",
           "reference_acl", "fig_acl_decomposition", "fig_mc_convergence"]
ANIMATIONS = ["reference", "medoid_injury_prone", "medoid_non_injury_prone"]
TABLES = [f"table{i}.{ext}" for i in (1, 2) for ext in ("csv", "md", "tex")]


def solved(path):
    """Input function: results/<solve source of the job's variant>/<path> (shards, perturbations)."""
    return lambda wildcards: f"results/{SOLVE_SOURCE[wildcards.variant]}/{path}"


def merged(path):
    """Input function: results/<landings source of the job's variant>/<path> (landings.h5)."""
    return lambda wildcards: f"results/{LANDINGS_SOURCE[wildcards.variant]}/{path}"


def referenced(path):
    """Input function: results/<reference source of the job's variant>/<path>."""
    return lambda wildcards: f"results/{REF_SOURCE[wildcards.variant]}/{path}"


def variant_targets(variant):
    out = [f"results/{variant}/recording.json", f"results/{variant}/summary.json",
           f"results/{variant}/classification.csv"]
    out += [f"results/{variant}/tables/{t}" for t in TABLES]
    out += [f"results/{variant}/figures/{f}.{ext}" for f in FIGURES for ext in ("pdf", "png", "caption.txt")]
    ext = VARIANTS[variant]["figures"]["animation"]["format"]
    out += [f"results/{variant}/animations/{a}.{ext}{tail}" for a in ANIMATIONS
            for tail in ("", ".html", ".caption.txt")]
    out += [f"results/{variant}/medoids.json", f"results/{variant}/coherence.json", f"results/{variant}/risk.json"]
    out += [f"results/{variant}/figures/fig_risk.{ext}" for ext in ("pdf", "png", "caption.txt")]
    return out


def all_targets():
    out = [t for v in VARIANTS for t in variant_targets(v)]
    # OP_per(0) refined, once per reference solved (beside the shards)
    out += sorted({f"results/{REF_SOURCE[v]}/op_per_0.json" for v in VARIANTS})
    if SWEEP:
        out += ["results/sweep/sweep.csv", "results/sweep/sweep.md", "results/sweep/fig_sweep.png",
                "results/sweep/paired.json", "results/sweep/fig_paired.png"]
    if os.path.exists("bench/results/sensitivity.json"):
        out += ["results/sensitivity/fig_sensitivity.png"]
    return out
