"""The study variants of a workflow config and the config subsets each rule depends on.

``workflow/rules/common.smk`` uses these when the workflow is parsed, and the jobs
(:mod:`skiacl.jobs`) and ``skiacl solve-landing`` use the same functions, so that both agree on
which variant's reference and solves a variant reuses (:func:`solve_sources`). Nothing here
imports CasADi or matplotlib, so parsing stays fast.
"""
from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Callable, Mapping

from . import __version__
from .config import STOP_RULE_KEYS, VARIANT_KEYS, canonical, canonical_json, config_hash, deep_merge, load_model_params
from .data import RecordingError, load_recording

__all__ = ["variant_configs", "noise_floor_variant", "shard_ranges", "final_shard_paths", "certified_shard_hash",
           "OP_PER_ONLY",
           "reference_config", "shard_config", "certify_config", "model_hash", "all_solve_sources", "solve_sources",
           "recording_window", "recording_options", "load_configured_recording", "check_recordings",
           "recording_is_synthetic"]

Log = Callable[[str], None]


def variant_configs(config: Mapping) -> dict[str, dict]:
    """The study variants of a validated, default-filled config: ``{"base": base, name: ...}``
    in the sweep's order. Each variant is the config without ``sweep`` and with the variant's
    ``model_overrides``, ``study``, ``ocp`` and ``recording`` deep-merged in; it carries its ``description``
    under ``variant_description`` (not part of any result's config)."""
    base = {k: copy.deepcopy(v) for k, v in config.items() if k != "sweep"}
    out = {"base": dict(base, variant_description="the base study")}
    for name, spec in (config.get("sweep") or {}).items():
        if name in out:
            raise ValueError(f"sweep: variant name {name!r} is reserved")
        over = {k: spec[k] for k in VARIANT_KEYS if k in spec}
        merged = deep_merge(base, over)
        merged["variant_description"] = str(spec.get("description", name))
        out[name] = merged
    return out


def noise_floor_variant(config: Mapping) -> str | None:
    """The sweep variant marked ``noise_floor: true`` (one that differs from base only in a solver
    option that must not change the answer: the numerical noise floor of every paired
    comparison), or None; more than one is a config error."""
    names = [name for name, spec in (config.get("sweep") or {}).items() if spec.get("noise_floor")]
    if len(names) > 1:
        raise ValueError(f"config: sweep variants {names} all set noise_floor: true; expected at most one")
    return names[0] if names else None


def shard_ranges(n: int, size: int) -> list[tuple[int, int]]:
    """Half-open global index ranges of the shards: shard k holds [k*size, min(n, (k+1)*size))."""
    n, size = int(n), int(size)
    if n < 1 or size < 1:
        raise ValueError(f"need n >= 1 and shard_size >= 1, got n={n}, shard_size={size}")
    return [(k * size, min(n, (k + 1) * size)) for k in range((n + size - 1) // size)]


def final_shard_paths(name: str, cfg: Mapping, sources: Mapping[str, Mapping],
                      results: str | os.PathLike = "results") -> list[str]:
    """The file that holds the final result of each of variant ``name``'s shards, in shard order
    (the merge's inputs): its own certified shards when it certifies, else the shards of its
    solve source (``sources``: :func:`all_solve_sources`)."""
    k = range(len(shard_ranges(cfg["study"]["n"], cfg["study"]["shard_size"])))
    if sources[name]["certify"]:
        return [os.path.join(results, name, "certified", f"shard_{i}.h5") for i in k]
    return [os.path.join(results, sources[name]["solves"], "shards", f"shard_{i}.h5") for i in k]


def certified_shard_hash(certify_cfg: Mapping) -> str:
    """The ``certify_config_hash`` a certified shard carries: the hash of the ``certify`` entry
    of :func:`certify_config`, the mapping the certify job is given."""
    return config_hash(dict(certify_cfg["certify"]))


# ocp settings that concern only OP_per(eps), not OP_ref (nor touchdown and t1): left out of the
# reference's config, so a variant changing only these shares the reference (OP_ref is not solved
# again). The reference's OP_per(0) is solved with their defaults; a shard whose settings define
# another OP_per(0) (e.g. other ipopt_per or fix_* values) solves its own (PerturbedProblem checks
# skiacl.ocp.settings.same_base_problem). tests/test_ocp_continuation.py checks that these are
# OcpSettings fields. ``refinement`` is not among them: the reference job refines OP_ref with it,
# and OP_per's boundary conditions come from the refined OP_ref (ReferenceSolution.study_states).
OP_PER_ONLY = ("per_guess", "warm_start_from", "homotopy_steps", "ipopt_per", "ipopt_warm", "extra_starts",
               "continuation", "fix_velocities_at_t1", "fix_ski_shape_at_t1", "fix_muscle_states_at_t1",
               "match_muscle_states_at_t1")


def reference_config(cfg: Mapping, model_hash: str, version: str) -> dict:
    """The config subset OP_ref depends on (the params of the recording and reference rules): the
    ``ocp`` section without the OP_per-only settings (:data:`OP_PER_ONLY`)."""
    ocp = {k: v for k, v in cfg["ocp"].items() if k not in OP_PER_ONLY}
    if isinstance(ocp.get("refinement"), Mapping):  # the landings' stop rule is not OP_ref's
        ocp["refinement"] = {k: v for k, v in ocp["refinement"].items() if k not in STOP_RULE_KEYS}
    return canonical({"model_parameters": cfg["model_parameters"], "model_overrides": cfg["model_overrides"],
                      "model_hash": model_hash, "skiacl_version": version, "recording": cfg["recording"],
                      "ocp": ocp})


def shard_config(cfg: Mapping, model_hash: str, version: str) -> dict:
    """The config subset the OP_per solves depend on: :func:`reference_config` with the whole
    ``ocp`` section, plus the study's ``n``, ``seed``, ``sd_deg`` and the audit settings; with
    ``ocp.refinement.envelope`` enabled also the decision its stop rule settles against
    (``ocp.refinement.decision``: the threshold, and the certification band when certification is
    on). Not the shard size or any figure setting, so changing those re-solves nothing. Its :func:`~skiacl.config.config_hash` is the ``config_hash`` of every
    shard and is checked by the merge."""
    out = reference_config(cfg, model_hash, version)
    out["ocp"] = copy.deepcopy(dict(cfg["ocp"]))
    out["study"] = {k: cfg["study"][k] for k in ("n", "seed", "sd_deg", "audit") if k in cfg["study"]}
    ref = out["ocp"].get("refinement")
    if isinstance(ref, Mapping) and ref.get("enabled") and (ref.get("envelope") or {}).get("enabled"):
        check_envelope_mesh(out["ocp"])
        # the refinement's stop rule settles landings against the threshold or the certification
        # band (skiacl.ocp.envelope), so the shards' solves depend on both
        cert = cfg["study"].get("certify") or {}
        ref["decision"] = {"threshold_n": float(cfg["study"]["threshold"]),
                           "band": [float(v) for v in cert["band"]] if cert.get("enabled") else None}
    return canonical(out)


def check_envelope_mesh(ocp: Mapping) -> None:
    """Refuse ``ocp.refinement.envelope`` on a mesh other than the one its levels were measured on
    (``envelope.fitted_for``: the study step, the levels' steps and the window), naming the key."""
    ref = ocp["refinement"]
    fit = (ref.get("envelope") or {}).get("fitted_for") or {}
    have = {"mesh_step": ocp.get("mesh_step"), "fine_steps": ref.get("fine_steps"), "window": ref.get("window")}
    for k, want in fit.items():
        got = have.get(k)
        if got is None or not _close(got, want):
            key = "ocp.mesh_step" if k == "mesh_step" else f"ocp.refinement.{k}"
            raise ValueError(f"{key} = {got!r}: ocp.refinement.envelope was measured with {k} {want!r} "
                             f"(ocp.refinement.envelope.fitted_for); refit it (bench/refine_envelope.py) or set "
                             f"ocp.refinement.envelope.enabled: false")


def _close(a, b) -> bool:
    """Numbers or equal-length lists of numbers equal to 1e-9 relative."""
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        a, b = list(a) if isinstance(a, (list, tuple)) else [a], list(b) if isinstance(b, (list, tuple)) else [b]
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    return abs(float(a) - float(b)) <= 1e-9 * max(abs(float(a)), abs(float(b)), 1.0)


def certify_config(cfg: Mapping, model_hash: str, version: str, *, shard_hash: str | None = None) -> dict | None:
    """What a certify job depends on beyond its shard: ``study.certify`` with the threshold (which
    landings are certified depends on it) and the shard's config hash; None when certification is
    off (the merge then reads the shards themselves). ``shard_hash``, when the caller has it, is
    ``config_hash(shard_config(cfg, model_hash, version))``."""
    cert = dict(cfg["study"].get("certify") or {})
    if not cert.get("enabled"):
        return None
    if shard_hash is None:
        shard_hash = config_hash(shard_config(cfg, model_hash, version))
    return canonical({"certify": {**cert, "threshold": float(cfg["study"]["threshold"])},
                      "shard_config_hash": shard_hash, "skiacl_version": version})


def model_hash(cfg: Mapping) -> str:
    """The hash of a variant's model parameters after its overrides (the ``model_hash`` of its
    reference and shard configs)."""
    return config_hash(load_model_params(cfg["model_parameters"], overrides=cfg["model_overrides"]))


def _first_with_same(variants: Mapping, key: Mapping, name: str):
    """The first variant (in order, base first) whose ``key`` equals that of ``name``."""
    return next(v for v in variants if key[v] == key[name])


def all_solve_sources(variants: Mapping[str, Mapping], *, model_hashes: Mapping[str, str] | None = None,
                      version: str = __version__) -> dict[str, dict]:
    """:func:`solve_sources` of every variant, {name: sources}, each hash computed once."""
    hashes = dict(model_hashes) if model_hashes is not None else {v: model_hash(c) for v, c in variants.items()}
    shard = {v: config_hash(shard_config(c, hashes[v], version)) for v, c in variants.items()}
    ref = {v: config_hash(reference_config(c, hashes[v], version)) for v, c in variants.items()}
    cert = {v: certify_config(c, hashes[v], version, shard_hash=shard[v]) for v, c in variants.items()}
    solves = {v: _first_with_same(variants, shard, v) for v in variants}
    landing_key = {v: (solves[v], config_hash(cert[v]) if cert[v] else None) for v in variants}
    return {v: {"reference": _first_with_same(variants, ref, v), "solves": solves[v],
                "landings": _first_with_same(variants, landing_key, v),
                "model_hash": hashes[v], "reference_hash": ref[v], "shard_hash": shard[v], "certify": cert[v]}
            for v in variants}


def solve_sources(variants: Mapping[str, Mapping], name: str, *, model_hashes: Mapping[str, str] | None = None,
                  version: str = __version__) -> dict:
    """Which variant's results variant ``name`` reuses, and the hashes that decide it.

    A variant whose OP_per solves would be identical to an earlier variant's (it changes only the
    threshold, the confidence, the certification, figure settings or the shard size) reuses that
    variant's shards (``solves``: the first variant, base first, with the same
    :func:`shard_config` hash). Its merged, certified landings (``landings``) depend on the
    solves and on the certification: the first variant with the same ``solves`` and the same
    :func:`certify_config` (with certification off, ``solves``). OP_ref (``reference``): the
    first variant with the same :func:`reference_config` hash.

    Returns ``{"reference", "solves", "landings"}`` (variant names) plus ``model_hash``,
    ``reference_hash``, ``shard_hash`` and ``certify`` (:func:`certify_config`) of ``name`` itself. ``model_hashes``
    ({variant: :func:`model_hash`}) saves recomputing them when the caller has them."""
    return all_solve_sources(variants, model_hashes=model_hashes, version=version)[name]


# ----------------------------------------------------------------------------- the recording
def recording_window(ocp: Mapping) -> dict:
    """Record length load_recording must find around touchdown for this ocp section (s)."""
    before = max(float(ocp["t1_before_touchdown"]), float(ocp.get("reference_before_touchdown") or 0.0))
    return {"min_duration_before": before, "required_after": float(ocp["reference_after_touchdown"])}


def recording_options(rec_cfg: Mapping) -> dict:
    """The loader's keyword arguments from a config's ``recording`` section (preset, columns,
    frame, resample_hz; absent or default entries left out, so a side-car's values apply)."""
    out = {}
    if rec_cfg.get("preset") is not None:
        out["preset"] = rec_cfg["preset"]
    if rec_cfg.get("columns"):
        out["columns"] = dict(rec_cfg["columns"])
    frame = {k: v for k, v in (rec_cfg.get("frame") or {}).items() if v is not None}
    if frame and frame != {"kind": "slope", "origin_m": [0.0, 0.0]}:
        out["frame"] = frame
    if rec_cfg.get("resample_hz") is not None:
        out["resample_hz"] = float(rec_cfg["resample_hz"])
    return out


def load_configured_recording(cfg: Mapping, log: Log | None = None):
    """The configured recording, loaded and checked exactly as the reference solve needs it
    (mesh step, the record length of the ocp horizon, the model's ranges of motion)."""
    params = load_model_params(cfg["model_parameters"], overrides=cfg["model_overrides"])
    return load_recording(cfg["recording"]["path"], mesh_step=float(cfg["ocp"]["mesh_step"]), params=params,
                          log=log, **recording_options(cfg["recording"]), **recording_window(cfg["ocp"]))


def check_recordings(variants: Mapping[str, Mapping]) -> None:
    """Validate the recording of every study variant now, as its recording rule will
    (``skiacl.data.load_recording`` with the mesh step, the model's ranges of motion and the
    record length the ocp horizon needs). Called when the workflow is parsed, so a bad recording
    stops even ``snakemake -n`` before any job runs. Raises ``RecordingError`` (a ``ValueError``)
    naming the config key, the file and, from the loader, the column and the row."""
    seen = set()
    for name, cfg in variants.items():
        key = canonical_json([cfg["recording"], cfg["ocp"]["mesh_step"], recording_window(cfg["ocp"]),
                              cfg["model_parameters"], cfg["model_overrides"]])
        if key in seen:
            continue
        seen.add(key)
        label = "config" if name == "base" else f"config (sweep variant {name!r})"
        path = cfg["recording"]["path"]
        try:
            load_configured_recording(cfg)
        except FileNotFoundError as exc:
            raise RecordingError(f"{label}: recording.path = {str(path)!r}: {exc}") from None
        except RecordingError as exc:
            raise RecordingError(f"{label}: recording.path = {str(path)!r}: {exc}") from None


def recording_is_synthetic(path: str | os.PathLike) -> bool:
    """The ``synthetic`` flag of a recording's JSON side-car, read without validating anything
    (the recording rule validates); False without a side-car. Used when the workflow is parsed,
    for the report captions."""
    side = Path(path).with_suffix(".json")
    try:
        return bool(json.loads(side.read_text(encoding="utf-8")).get("synthetic", False))
    except (OSError, ValueError, AttributeError):
        return False
