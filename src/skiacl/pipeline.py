"""The library side of the Snakemake workflow: one function per rule, plus config helpers.

The scripts in ``workflow/scripts/`` only unpack ``snakemake.input/output/params/log`` and call
the ``run_*`` functions here, inside :func:`job_environment` (thread limits, log redirection).
Every ``run_*`` function takes plain paths and values, so it can be called (and debugged)
without Snakemake::

    from skiacl import pipeline
    pipeline.run_perturbations("perturbations.csv", n=24, seed=20190101, sd_deg={...})

The config helpers (:func:`variant_configs`, :func:`shard_ranges`, :func:`reference_config`,
:func:`shard_config`, :func:`certify_config`) are used by ``workflow/rules/common.smk`` when the
workflow is parsed; they import nothing heavy, so parsing stays fast. Heavy modules (numpy,
casadi, matplotlib) are imported inside the functions, after :func:`job_environment` has limited
the threads.

Rule -> function: recording -> :func:`run_recording`; reference -> :func:`run_reference`;
perturbations -> :func:`run_perturbations`; shard -> :func:`run_shard`; certify ->
:func:`run_certify`; merge ->
:func:`run_merge`; classify -> :func:`run_classify`; statistics -> :func:`run_statistics`;
fig_* -> :func:`run_fig_model`, :func:`run_fig_peak_histograms`, :func:`run_fig_posture_boxplots`,
:func:`run_fig_medoid_stick_figures`, :func:`run_fig_reference_acl`; sweep -> :func:`run_sweep`;
medoids -> :func:`run_medoids`; animate_* -> :func:`run_animation`.
"""
from __future__ import annotations

import contextlib
import copy
import json
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from .config import canonical_json
from .fileio import sha256_file, write_json_atomic, write_text_atomic

__all__ = ["THREAD_VARIABLES", "limit_threads", "job_environment", "deep_merge", "canonical",
           "variant_configs", "shard_ranges", "reference_config", "shard_config", "certify_config",
           "recording_is_synthetic",
           "check_recordings", "recording_options", "run_export_medoids", "solve_landing", "perturbed_problem",
           "perturbations_for",
           "run_recording", "run_reference", "run_perturbations", "run_shard", "run_certify", "run_merge", "run_classify",
           "run_statistics", "run_fig_model", "run_fig_peak_histograms", "run_fig_posture_boxplots",
           "run_fig_medoid_stick_figures", "run_fig_reference_acl", "run_medoids", "medoid_caption_numbers",
           "medoid_panels", "reference_acl_figure",
           "run_animation", "run_sweep", "count_retried",
           "SYNTHETIC_NOTE"]

Log = Callable[[str], None]

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "GOTO_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
SYNTHETIC_NOTE = "SYNTHETIC demonstration recording"


# ----------------------------------------------------------------------------- job environment
def limit_threads(n: int = 1) -> None:
    """Set the OpenMP/BLAS thread variables to ``n``. Takes effect only for libraries loaded
    afterwards: call it before numpy, scipy or casadi are imported."""
    for var in THREAD_VARIABLES:
        os.environ[var] = str(int(n))


def _stamp(msg: str) -> None:
    print(f"[{time.strftime('%Y-%m-%d %H:%M:%S')}] {msg}", flush=True)


@contextlib.contextmanager
def job_environment(log_path: str | os.PathLike | None, threads: int = 1) -> Iterator[Log]:
    """Run a workflow job: limit threads to ``threads``, send stdout and stderr (of Python and of
    C libraries such as IPOPT: file descriptors 1 and 2) to ``log_path``, yield a time-stamped
    log function. An exception is written to the log with its traceback and re-raised, so the job
    fails and Snakemake shows the log."""
    preloaded = [m for m in ("numpy", "scipy", "casadi") if m in sys.modules]
    limit_threads(threads)
    if log_path is None:
        yield _stamp
        return
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    old = (sys.stdout, sys.stderr)
    with open(log_path, "w", buffering=1, encoding="utf-8") as fh:
        os.dup2(fh.fileno(), 1)
        os.dup2(fh.fileno(), 2)
        sys.stdout = sys.stderr = fh
        try:
            _stamp(f"job started, pid {os.getpid()}, {threads} thread(s) "
                   f"({', '.join(f'{v}={os.environ[v]}' for v in THREAD_VARIABLES[:2])})")
            if preloaded:
                _stamp(f"warning: {preloaded} were imported before the thread limits were set")
            t0 = time.perf_counter()
            yield _stamp
            _stamp(f"job finished in {time.perf_counter() - t0:.1f} s")
        except BaseException:
            traceback.print_exc(file=fh)
            fh.flush()
            raise
        finally:
            fh.flush()
            sys.stdout, sys.stderr = old
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


# ----------------------------------------------------------------------------- config helpers
def deep_merge(base: Mapping, override: Mapping) -> dict:
    """``base`` with ``override`` merged in: mappings are merged key by key (recursively), any
    other value of ``override`` replaces the base value. Neither input is modified."""
    out = copy.deepcopy(dict(base))
    for k, v in override.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def canonical(obj: Any) -> Any:
    """``obj`` with every mapping's keys sorted (via canonical JSON): a stable ``repr``, so that
    Snakemake's params trigger fires on content changes only, not on key order."""
    return json.loads(canonical_json(obj))


VARIANT_KEYS = ("model_overrides", "study", "ocp")


def variant_configs(config: Mapping) -> dict[str, dict]:
    """The study variants of a validated, default-filled config: ``{"base": base, name: ...}``
    in the sweep's order. Each variant is the config without ``sweep`` and with the variant's
    ``model_overrides``, ``study`` and ``ocp`` deep-merged in; it carries its ``description``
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


def shard_ranges(n: int, size: int) -> list[tuple[int, int]]:
    """Half-open global index ranges of the shards: shard k holds [k*size, min(n, (k+1)*size))."""
    n, size = int(n), int(size)
    if n < 1 or size < 1:
        raise ValueError(f"need n >= 1 and shard_size >= 1, got n={n}, shard_size={size}")
    return [(k * size, min(n, (k + 1) * size)) for k in range((n + size - 1) // size)]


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
    return canonical({"model_parameters": cfg["model_parameters"], "model_overrides": cfg["model_overrides"],
                      "model_hash": model_hash, "skiacl_version": version, "recording": cfg["recording"],
                      "ocp": ocp})


def shard_config(cfg: Mapping, model_hash: str, version: str) -> dict:
    """The config subset the OP_per solves depend on: :func:`reference_config` with the whole
    ``ocp`` section, plus the study's ``n``, ``seed``, ``sd_deg`` and the audit settings. Not the
    shard size, the threshold, the certification or any figure setting, so changing those
    re-solves nothing. Its :func:`~skiacl.config.config_hash` is the ``config_hash`` of every
    shard and is checked by the merge."""
    out = reference_config(cfg, model_hash, version)
    out["ocp"] = cfg["ocp"]
    out["study"] = {k: cfg["study"][k] for k in ("n", "seed", "sd_deg", "audit") if k in cfg["study"]}
    return canonical(out)


def certify_config(cfg: Mapping, model_hash: str, version: str) -> dict | None:
    """What a certify job depends on beyond its shard: ``study.certify`` with the threshold (which
    landings are certified depends on it) and the shard's config hash; None when certification is
    off (the merge then reads the shards themselves)."""
    from .config import config_hash
    cert = dict(cfg["study"].get("certify") or {})
    if not cert.get("enabled"):
        return None
    return canonical({"certify": {**cert, "threshold": float(cfg["study"]["threshold"])},
                      "shard_config_hash": config_hash(shard_config(cfg, model_hash, version)),
                      "skiacl_version": version})


def recording_is_synthetic(path: str | os.PathLike) -> bool:
    """The ``synthetic`` flag of a recording's JSON side-car, read without validating anything
    (the recording rule validates); False without a side-car. Used when the workflow is parsed,
    for the report captions."""
    side = Path(path).with_suffix(".json")
    try:
        return bool(json.loads(side.read_text(encoding="utf-8")).get("synthetic", False))
    except (OSError, ValueError, AttributeError):
        return False


def check_recordings(variants: Mapping[str, Mapping]) -> None:
    """Validate the recording of every study variant now, as its recording rule will
    (``skiacl.data.load_recording`` with the mesh step, the model's ranges of motion and the
    record length the ocp horizon needs). Called when the workflow is parsed, so a bad recording
    stops even ``snakemake -n`` before any job runs. Raises ``RecordingError`` (a ``ValueError``)
    naming the config key, the file and, from the loader, the column and the row."""
    from .data import RecordingError
    seen = set()
    for name, cfg in variants.items():
        key = canonical_json([cfg["recording"], cfg["ocp"]["mesh_step"], _recording_window(cfg["ocp"]),
                              cfg["model_parameters"], cfg["model_overrides"]])
        if key in seen:
            continue
        seen.add(key)
        label = "config" if name == "base" else f"config (sweep variant {name!r})"
        path = cfg["recording"]["path"]
        try:
            _load_recording(cfg)
        except FileNotFoundError as exc:
            raise RecordingError(f"{label}: recording.path = {str(path)!r}: {exc}") from None
        except RecordingError as exc:
            raise RecordingError(f"{label}: recording.path = {str(path)!r}: {exc}") from None


def _write_json(path: str | os.PathLike, obj: Any) -> None:
    """Atomic, human-readable JSON (sorted keys, NaN written as null; :mod:`skiacl.fileio`)."""
    write_json_atomic(path, obj, nan_as_null=True)


def _read_json(path: str | os.PathLike) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _model(cfg: Mapping):
    from .model import SkierModel
    return SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])


def _recording_window(ocp: Mapping) -> dict:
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


def _load_recording(cfg: Mapping, log: Log | None = None):
    """The configured recording, loaded and checked exactly as the reference solve needs it
    (mesh step, the record length of the ocp horizon, the model's ranges of motion)."""
    from .config import load_model_params
    from .data import load_recording
    params = load_model_params(cfg["model_parameters"], overrides=cfg["model_overrides"])
    return load_recording(cfg["recording"]["path"], mesh_step=float(cfg["ocp"]["mesh_step"]), params=params,
                          log=log, **recording_options(cfg["recording"]), **_recording_window(cfg["ocp"]))


# ----------------------------------------------------------------------------- rules
def run_recording(out_json: str | os.PathLike, cfg: Mapping, log: Log = _stamp) -> dict:
    """Validate the configured recording (``skiacl.data.load_recording`` with the mesh step, the
    model's ranges of motion and the record length the ocp horizon needs) and write a summary:
    file and hashes, sampling rate (Hz), duration (s), touchdown (s) and its source, synthetic flag."""
    path = Path(cfg["recording"]["path"])
    log(f"validating recording {path}")
    rec = _load_recording(cfg, log=log)
    meta = rec.meta
    side = path.with_suffix(".json")
    synthetic = bool(meta.get("synthetic", False))
    summary = {"path": str(path), "sha256": sha256_file(path),
               "sidecar": str(side) if side.exists() else None,
               "sidecar_sha256": sha256_file(side) if side.exists() else None,
               "sampling_rate_hz": float(rec.sampling_rate), "duration_s": float(rec.duration),
               "start_s": float(rec.time[0]), "end_s": float(rec.time[-1]), "n_samples": int(rec.time.size),
               "touchdown_s": rec.touchdown_time, "touchdown_source": rec.touchdown_source,
               "touchdown_estimate_s": rec.touchdown_estimate, "synthetic": synthetic,
               "source": meta.get("source"), "slope_deg": meta.get("slope_deg"),
               "body_mass_kg": meta.get("body_mass_kg"), "body_height_m": meta.get("body_height_m"),
               "landing_height_m": (meta.get("landing_height_m")
                                    or (meta.get("parameters") or {}).get("landing_height_m")),
               # how an OpenSim file was read (column map, dropped columns, resampling, frame)
               **{k: meta[k] for k in ("column_map", "dropped_columns", "resampled", "frame_transform")
                  if k in meta}}
    log(f"{rec.time.size} samples at {rec.sampling_rate:.1f} Hz, {rec.duration:.3f} s, touchdown "
        f"{rec.touchdown_time:.4f} s ({rec.touchdown_source})" + ("; SYNTHETIC recording" if synthetic else ""))
    _write_json(out_json, summary)
    return summary


def refinement_summary(rf) -> dict:
    """A refinement's outcome (:class:`skiacl.ocp.refine.Refinement`) as JSON: the study mesh's and
    the final level's peaks (N per knee), the numerical error bar (the last level change), the
    objective and its change, and every level."""
    lv0, lvf = rf.levels[0], rf.levels[rf.final_level]
    return {"final_level": int(rf.final_level), "converged": bool(rf.converged),
            "study_mesh_peak_acl_n": {"r": lv0.peak_acl[0], "l": lv0.peak_acl[1]},
            "peak_acl_n": {"r": lvf.peak_acl[0], "l": lvf.peak_acl[1]},
            "peak_acl_error_n": {"r": float(rf.peak_error[0]), "l": float(rf.peak_error[1])},
            "study_mesh_objective": lv0.j2, "objective": lvf.j2, "objective_error": float(rf.j2_error),
            "touchdown_s": lvf.touchdown,
            "levels": [{k: v for k, v in lv.__dict__.items()} for lv in rf.levels]}


def _unperturbed_figures(model, ref, log: Log = _stamp) -> dict:
    """The reference's landing height from its own solution and OP_per(0)'s status, J2,
    touchdown, landing height, IGC posture and peak ACL per knee on the study mesh (for
    reference.json); with ``ocp.refinement`` enabled also OP_per(0) refined like every landing
    (``op_per_0.refinement``: its levels, final peaks and their error bar)."""
    import numpy as np

    from .ocp.collocation import Mesh
    from .ocp.problems import analyse, landing_height
    r = ref.record
    f = ref.final  # the reported OP_ref solve
    out = {"landing_height_solution": landing_height(model, f.X, f.t, float(f.analysis.touchdown))}
    if ref.base is None:
        out["op_per_0"] = {"status": "not solved", "reason": ref.base_failure}
        return out
    t = r.t[ref.k1:]
    an = analyse(model, Mesh(float(t[0]), np.diff(t)), ref.base.X, ref.settings.touchdown_threshold)
    out["op_per_0"] = {"status": ref.base.status, "return_status": ref.base.return_status,
                       "iterations": int(ref.base.iterations), "j2": float(ref.base.objective),
                       "touchdown_s": float(an.touchdown), **landing_height(model, ref.base.X, t, an.touchdown),
                       "igc_posture_deg": {k: float(v) for k, v in an.igc_posture.items()},
                       "peak_acl_n": {"r": float(an.peak_acl[0]), "l": float(an.peak_acl[1])},
                       "peak_time_after_igc_s": {"r": float(an.peak_time_after_igc[0]),
                                                 "l": float(an.peak_time_after_igc[1])}}
    from .ocp.refine import RefinementSettings
    if RefinementSettings.from_dict(ref.settings.refinement).enabled:
        from .ocp import PerturbedProblem
        res = PerturbedProblem(model, ref, ref.settings, log=log).solve(np.zeros(7), index=-1)
        if res.refinement is not None:
            rs = refinement_summary(res.refinement)
            out["op_per_0"]["refinement"] = rs  # peak_acl_n and j2 above stay the study mesh's
            log(f"OP_per(0) refined: level {rs['final_level']}, peak ACL R {rs['peak_acl_n']['r']:.0f} N "
                f"+- {rs['peak_acl_error_n']['r']:.0f}, L {rs['peak_acl_n']['l']:.0f} N "
                f"+- {rs['peak_acl_error_n']['l']:.0f}, converged {rs['converged']}")
    return out


def run_reference(out_h5: str | os.PathLike, out_json: str | os.PathLike, recording_json: str | os.PathLike,
                  cfg: Mapping, *, allow_failed: bool = False, extra_provenance: Mapping | None = None,
                  log: Log = _stamp) -> dict:
    """Solve OP_ref on the recording and save it (``skiacl.ocp.io.save_reference``: touchdown,
    IGC posture, t1, trajectories, provenance) plus a JSON summary. ``cfg`` is
    :func:`reference_config`. A reference that did not converge raises unless ``allow_failed``;
    the failed solution is then kept next to the output as ``<out>.failed.h5`` for inspection."""
    import numpy as np

    from .ocp import OcpSettings, TrackingData, solve_study_reference
    from .ocp.io import save_reference
    from .provenance import provenance

    rec_summary = _read_json(recording_json)
    settings = OcpSettings.from_dict(cfg["ocp"])
    rec = _load_recording(cfg)
    model = _model(cfg)
    ref = solve_study_reference(model, TrackingData.from_recording(rec), settings, log=log)
    r = ref.record
    pa = ref.final.analysis  # the refined OP_ref's peaks when ocp.refinement is enabled
    extra = {"kind_of_run": "OP_ref", "recording": str(cfg["recording"]["path"]),
             "recording_sha256": rec_summary["sha256"], "synthetic_recording": bool(rec_summary["synthetic"]),
             "model_hash": cfg["model_hash"], **dict(extra_provenance or {})}
    prov = provenance(cfg, extra=extra)
    summary = {"status": r.status, "return_status": r.return_status, "iterations": r.iterations,
               "objective": r.objective, "max_violation": r.max_violation, "wall_seconds": r.wall_seconds,
               "build_seconds": ref.build_seconds, "touchdown_s": float(pa.touchdown),
               "study_mesh_touchdown_s": ref.touchdown, "t1_s": ref.t1, "k1": ref.k1,
               "mesh": ref.mesh.describe(), "n_intervals": int(ref.mesh.n),
               "igc_posture_deg": {k: float(v) for k, v in pa.igc_posture.items()},
               "peak_acl_n": {"r": float(pa.peak_acl[0]), "l": float(pa.peak_acl[1])},
               "peak_time_after_igc_s": {"r": float(pa.peak_time_after_igc[0]), "l": float(pa.peak_time_after_igc[1])},
               "rms_tracking_error": ref.rms_error, "synthetic_recording": bool(rec_summary["synthetic"]),
               "landing_height_m": rec_summary.get("landing_height_m"), "config_hash": prov["config_hash"]}
    summary["t1_alignment"] = ref.t1_alignment
    if ref.refinement is not None:
        summary["refinement"] = refinement_summary(ref.refinement)
    summary.update(_unperturbed_figures(model, ref, log=log))
    log(f"touchdown {pa.touchdown:.4f} s (study mesh {ref.touchdown:.4f} s), t1 {ref.t1:.4f} s (node {ref.k1}); "
        f"peak ACL R {pa.peak_acl[0]:.0f} N, "
        f"L {pa.peak_acl[1]:.0f} N; RMS tracking error " + ", ".join(f"{k} {v:.3g}" for k, v in ref.rms_error.items()))
    if not r.ok:
        msg = (f"OP_ref did not converge: status {r.status} ({r.return_status}) after {r.iterations} iterations, "
               f"max dynamics residual {r.max_violation:.2e}")
        if not allow_failed:
            failed = Path(str(out_h5) + ".failed.h5")
            save_reference(failed, ref, prov)
            log(f"{msg}; kept the unconverged solution as {failed}")
            raise RuntimeError(msg + " (set study.allow_failed_reference: true to continue anyway)")
        log(f"WARNING: {msg}; continuing because study.allow_failed_reference is true")
    if not np.isfinite(ref.touchdown):  # pragma: no cover - solve_reference raises first
        raise RuntimeError("OP_ref solution has no touchdown")
    save_reference(out_h5, ref, prov)
    _write_json(out_json, summary)
    log(f"wrote {out_h5} and {out_json}")
    return summary


def _write_csv(frame, out_csv: str | os.PathLike) -> None:
    """Write a DataFrame as CSV at full float precision, atomically (:mod:`skiacl.fileio`)."""
    write_text_atomic(out_csv, frame.to_csv(index=False, float_format="%.17g"))


def run_perturbations(out_csv: str | os.PathLike, *, n: int, seed: int, sd_deg: Mapping[str, float],
                      log: Log = _stamp) -> None:
    """All perturbations of the study (deg), one independent random stream per global landing
    index (``skiacl.study.perturbations``), as CSV (``index``, ``eps_<posture>``; full precision)."""
    from .study.perturbations import perturbation_table
    table = perturbation_table(int(seed), int(n), dict(sd_deg))
    _write_csv(table, out_csv)
    log(f"wrote {n} perturbations (seed {seed}, SD {dict(sd_deg)} deg) to {out_csv}")


def perturbations_for(csv: str | os.PathLike, start: int, stop: int, seed: int, sd_deg: Mapping) -> "Any":
    """Rows [start, stop) of the perturbation table, checked against a fresh draw."""
    import numpy as np
    import pandas as pd

    from .ocp.settings import POSTURE
    from .study.perturbations import draw_perturbations
    table = pd.read_csv(csv, float_precision="round_trip")
    rows = table[(table["index"] >= start) & (table["index"] < stop)].sort_values("index")
    if rows["index"].tolist() != list(range(start, stop)):
        raise ValueError(f"{csv}: does not hold the landing indices [{start}, {stop})")
    eps = rows[[f"eps_{p}" for p in POSTURE]].to_numpy(float)
    fresh = draw_perturbations(int(seed), stop - start, dict(sd_deg), start=start)
    if not np.array_equal(eps, fresh):
        raise ValueError(f"{csv}: perturbations of [{start}, {stop}) differ from the draw of seed {seed} "
                         f"with SD {dict(sd_deg)}: the table is stale")
    return eps


def perturbed_problem(cfg: Mapping, reference_h5: str | os.PathLike, *, print_level: int | None = None,
                       log: Log = _stamp):
    """OP_per of a study (``cfg`` is :func:`shard_config`) around its reference, built as every
    shard job builds it (also used by :func:`solve_landing`); ``print_level`` overrides IPOPT's."""
    from .ocp import OcpSettings, PerturbedProblem
    from .ocp.io import load_reference
    settings = OcpSettings.from_dict(cfg["ocp"])
    if print_level is not None:  # in every option set OP_per merges (ipopt_warm comes last)
        for name in ("ipopt_per", "ipopt_warm"):
            setattr(settings, name, {**getattr(settings, name), "print_level": int(print_level)})
    return PerturbedProblem(_model(cfg), load_reference(reference_h5), settings, log=log)


def run_shard(out_h5: str | os.PathLike, reference_h5: str | os.PathLike, perturbations_csv: str | os.PathLike,
              cfg: Mapping, *, start: int, stop: int, extra_provenance: Mapping | None = None,
              log: Log = _stamp) -> list:
    """Solve OP_per for the landings [start, stop): OP_per is built once for the reference, then
    each landing is solved from its perturbation; a failed solve is stored with its status. Writes
    one HDF5 shard (``skiacl.study.store.write_shard``, atomic). ``cfg`` is :func:`shard_config`.
    The audited landings (``study.audit``) are also solved from the audit's starts, into their
    attempts. Certification is the next job's (:func:`run_certify`)."""
    from .provenance import provenance
    from .study.store import software_versions, write_shard

    start, stop = int(start), int(stop)
    study = cfg["study"]
    eps = perturbations_for(perturbations_csv, start, stop, study["seed"], study["sd_deg"])
    t0 = time.perf_counter()
    problem = perturbed_problem(cfg, reference_h5, log=log)
    log(f"OP_per built in {time.perf_counter() - t0:.1f} s; solving landings [{start}, {stop})")
    results, n = [], stop - start
    audited, auditor = _audit_plan(cfg, problem, start, stop, log)
    for k, i in enumerate(range(start, stop)):
        res = problem.solve(eps[k], index=i)
        rec = res.record
        if i in audited:  # the classification-stability audit: independent starts, in the attempts
            rec.attempts = list(rec.attempts) + auditor.entries(auditor.solve_results(eps[k], index=i), index=i)
        rf, fin = res.refinement, res.final
        mesh_note = ""
        if rf is not None:
            mesh_note = (f" after {rf.final_level} refinement level(s), {res.iterations} iterations in all, "
                         f"{'converged' if rf.converged else 'NOT converged'} within the tolerance, error "
                         f"{rf.peak_error[0]:.0f}/{rf.peak_error[1]:.0f} N")
        log(f"landing {k + 1} of {n} (global index {i}): {rec.status} ({rec.return_status}), "
            f"{rec.iterations} iterations, {rec.wall_seconds:.1f} s; peak ACL R {fin.analysis.peak_acl[0]:.0f} N, "
            f"L {fin.analysis.peak_acl[1]:.0f} N{mesh_note}; attempts {';'.join(rec.attempts)}")
        results.append(res)
    extra = {"kind_of_run": "OP_per shard", "root_seed": int(study["seed"]), "index_start": start,
             "index_stop": stop, "model_hash": cfg["model_hash"], "reference_sha256": sha256_file(reference_h5),
             **software_versions(), **dict(extra_provenance or {})}
    prov = provenance(cfg, extra=extra, timestamp=False)
    write_shard(out_h5, results, prov, index_range=(start, stop))
    ok = sum(r.record.ok for r in results)
    log(f"wrote {out_h5}: {ok} of {n} landings converged or acceptable")
    return results


def _audit_plan(cfg: Mapping, problem, start: int, stop: int, log: Log) -> tuple[set, Any]:
    """The audited landings of [start, stop) (``study.audit``, :func:`skiacl.study.audit.audit_sample`)
    and one solver of the audit's starts (None when none is audited here)."""
    from .study.audit import audit_sample
    study = cfg["study"]
    a = study.get("audit") or {}
    sample = audit_sample(study["seed"], study["n"], a.get("fraction", 0.0), a.get("min_landings", 0))
    mine = {i for i in sample if start <= i < stop}
    if not mine:
        return set(), None
    from .ocp.audit import Auditor
    starts = list(a.get("starts", []))
    log(f"classification-stability audit: landings {sorted(mine)} of this shard, starts {starts}")
    return mine, Auditor(problem.model, problem.ref, problem.s, starts, base=problem.base, log=log)


def run_certify(shard_h5: str | os.PathLike, out_h5: str | os.PathLike, reference_h5: str | os.PathLike,
                perturbations_csv: str | os.PathLike, cfg: Mapping, certify: Mapping, *,
                extra_provenance: Mapping | None = None, log: Log = _stamp) -> dict:
    """Certify the landings of one shard (:mod:`skiacl.ocp.certify`): those whose deciding peak
    is in ``certify['band']`` x ``certify['threshold']`` (or, with ``uncertain``, whose class could
    flip within their mesh error) are solved again from ``certify['starts']`` and the lowest-J2
    solution is stored; every other landing is copied unchanged. ``cfg`` is the shard's
    :func:`shard_config` (it builds OP_per, only when some landing is certified), ``certify``
    :func:`certify_config`'s ``certify``. Writes ``out_h5`` (atomic, the shard's layout and
    provenance plus ``certify_*`` keys: the certification's config, hash, versions and commit, the
    certified indices, its wall seconds and ``extra_provenance``). Returns {index: Choice} of the
    certified landings."""
    from .config import config_hash
    from .ocp.certify import Branch, certified_landing, certify as certify_one, needs_certification
    from .provenance import provenance
    from .study.store import read_landings, read_provenance, rewrite_shard

    thr, band, unc = float(certify["threshold"]), list(certify["band"]), bool(certify["uncertain"])
    prov_in = read_provenance(shard_h5)
    if prov_in.get("config_hash") != config_hash(cfg):
        raise ValueError(f"{shard_h5}: config_hash {prov_in.get('config_hash')} is not that of this study's solves "
                         f"({config_hash(cfg)}): the shard belongs to another configuration")
    df = read_landings(shard_h5)
    done = df["index"][df["certified"] | df["attempts"].str.contains("certified:", regex=False)].tolist()
    if done:
        raise ValueError(f"{shard_h5}: landings {done[:10]} are certified already (a shard written by skiacl "
                         "0.7.0, whose shard job certified): a shard is certified once")
    branches = [Branch.from_row(row) for row in df.to_dict("records")]
    todo = [b for b in branches if needs_certification(b, thr, band, unc)]
    log(f"certification of {shard_h5}: {len(todo)} of {len(branches)} landings have their deciding peak in "
        f"{band} x {thr:g} N{' or are numerically uncertain' if unc else ''}; starts {list(certify['starts'])}")
    choices, replace, update = {}, [], {}
    t_all = time.perf_counter()
    if todo:
        from .ocp.audit import Auditor
        study = cfg["study"]
        lo, hi = int(df["index"].min()), int(df["index"].max()) + 1
        eps = perturbations_for(perturbations_csv, lo, hi, study["seed"], study["sd_deg"])
        problem = perturbed_problem(cfg, reference_h5, log=log)
        auditor = Auditor(problem.model, problem.ref, problem.s, list(certify["starts"]), base=problem.base, log=log)
        for k, b in enumerate(todo):
            t0 = time.perf_counter()
            solved = auditor.solve_results(eps[b.index - lo], index=b.index)
            c = certify_one(b, solved, thr)
            choices[b.index] = c.choice
            if c.winner is None:
                update[b.index] = {"attempts": c.attempts, "iterations": c.iterations, "wall_seconds": c.wall_seconds,
                                   "certified": 1, "certify_tie": int(bool(c.choice.tie))}
            else:
                replace.append(certified_landing(c, b, eps[b.index - lo]))
            sols = "; ".join(e for e in c.attempts if e.startswith("certify_"))
            log(f"landing {k + 1} of {len(todo)} certified (global index {b.index}): {c.choice.chosen} reported"
                f"{f', tie {c.choice.tie}' if c.choice.tie else ''}; {time.perf_counter() - t0:.1f} s; {sols}")
    extra = {f"certify_{k}": v for k, v in provenance(dict(certify), timestamp=False).items()}
    extra.update({"certify_n": len(todo), "certify_indices": [b.index for b in todo],
                  "certify_wall_seconds": round(time.perf_counter() - t_all, 3)})
    extra.update({(k if k.startswith("certify_") else f"certify_{k}"): v for k, v in (extra_provenance or {}).items()})
    rewrite_shard(shard_h5, out_h5, replace=replace, update=update, provenance=extra)
    log(f"wrote {out_h5}: {len(todo)} certified, {len(replace)} by another start's solution")
    return choices


def run_merge(shards: Sequence[str | os.PathLike], out_h5: str | os.PathLike, *, expected_config_hash: str,
              n: int, log: Log = _stamp) -> None:
    """Merge the shards of a study into one results file (``merge_shards``: config hash, index
    ranges, mesh and layout checked; certified shards must agree on their certification,
    ``certify_config_hash``)."""
    from .study.store import content_hash, merge_shards
    merge_shards(list(shards), out_h5, expected_config_hash=expected_config_hash, expected_range=(0, int(n)),
                 strict_keys=("config_hash", "root_seed", "certify_config_hash"))
    log(f"merged {len(shards)} shard(s), {n} landings, into {out_h5}; content sha256 {content_hash(out_h5)}")


def _first_variant_with_same(variants: Mapping[str, Mapping], name: str, key: Callable[[str], str]) -> str:
    """The first variant (in order, base first) whose ``key`` equals that of ``name`` (the rule of
    ``workflow/rules/common.smk``: such variants share one reference or one set of solves)."""
    target = key(name)
    return next(v for v in variants if key(v) == target)


def solve_landing(config: Mapping, index: int, *, variant: str = "base", results: str | os.PathLike = "results",
                  print_level: int = 5, log: Log = _stamp) -> tuple[Any, dict | None, dict]:
    """Solve OP_per again for landing ``index`` of a finished (or partly run) study, for
    debugging, with IPOPT's ``print_level`` (5: the full iteration log on stdout). Nothing is
    written. ``config`` is the validated workflow config (e.g.
    :func:`skiacl.studyconfig.load_workflow_config`), ``results`` the workflow's results directory.

    Uses exactly what the shard job used: the variant's ``reference.h5`` (refused if it was
    solved for another configuration), its perturbation (``perturbations.csv`` when present,
    checked against a fresh draw of ``SeedSequence(seed, spawn_key=(index,))``) and the same ocp
    settings. Returns the ``LandingResult``, the stored row of the landing's shard (the study
    path's solution; or of ``landings.h5`` when the shard is gone) as a dict (``None`` if not
    solved yet) and a dict of the paths used."""
    import h5py
    import numpy as np

    from . import __version__
    from .config import config_hash, load_model_params
    from .ocp.settings import POSTURE
    from .study.perturbations import perturbation
    from .study.store import read_landings

    variants = variant_configs(config)
    if variant not in variants:
        raise ValueError(f"no study variant {variant!r} (the config has {', '.join(variants)})")
    hashes = {v: config_hash(load_model_params(c["model_parameters"], overrides=c["model_overrides"]))
              for v, c in variants.items()}
    cfg = shard_config(variants[variant], hashes[variant], __version__)
    n, seed, sd = int(cfg["study"]["n"]), int(cfg["study"]["seed"]), cfg["study"]["sd_deg"]
    index = int(index)
    if not 0 <= index < n:
        raise ValueError(f"landing index {index} is outside the study's range 0..{n - 1} (study.n = {n})")
    ref_key = lambda v: config_hash(reference_config(variants[v], hashes[v], __version__))  # noqa: E731
    sol_key = lambda v: config_hash(shard_config(variants[v], hashes[v], __version__))  # noqa: E731
    ref_src = _first_variant_with_same(variants, variant, ref_key)
    sol_src = _first_variant_with_same(variants, variant, sol_key)
    root = Path(results)
    ref_h5 = root / ref_src / "reference.h5"
    if not ref_h5.is_file():
        raise ValueError(f"{ref_h5}: no reference solution; run the workflow first (its reference rule)")
    with h5py.File(ref_h5, "r") as f:
        ref_hash = f.attrs.get("config_hash")
    if ref_hash != ref_key(variant):
        raise ValueError(f"{ref_h5} was solved for another configuration (config_hash {ref_hash}, this config "
                         f"has {ref_key(variant)}): rerun the workflow with this config first")
    csv = root / variant / "perturbations.csv"
    if csv.is_file():
        eps = perturbations_for(csv, index, index + 1, seed, sd)[0]
    else:
        eps = perturbation(seed, index, sd)
    stored, stored_from = None, None
    k = next((j for j, (a, b) in enumerate(shard_ranges(n, variants[sol_src]["study"]["shard_size"]))
              if a <= index < b), None)
    # the shard first: it holds the study path's solution, which this solve repeats (landings.h5
    # holds the certified one, possibly from another start)
    for cand in (root / sol_src / "shards" / f"shard_{k}.h5", root / sol_src / "landings.h5"):
        if cand.is_file():
            df = read_landings(cand)
            rows = df[df["index"] == index]
            if len(rows):
                stored, stored_from = rows.iloc[0].to_dict(), cand
                break
    log(f"landing {index} of variant {variant!r}: reference {ref_h5}, perturbation (deg) "
        + ", ".join(f"{p} {v:.4g}" for p, v in zip(POSTURE, eps)))
    problem = perturbed_problem(cfg, ref_h5, print_level=print_level, log=log)
    log(f"solving landing {index} (IPOPT print_level {int(print_level)})")
    sys.stdout.flush()
    res = problem.solve(np.asarray(eps, float), index=index)
    sys.stdout.flush()
    return res, stored, {"reference": str(ref_h5), "perturbations": str(csv) if csv.is_file() else None,
                         "stored": str(stored_from) if stored_from else None}


def count_retried(attempts: Sequence[str], status: Sequence[str] | None = None) -> int:
    """Landings solved only after a fallback (a homotopy step, or the warm start after the
    continuation lost its branch) and, when ``status`` is given, with a converged or acceptable
    result (a landing that failed after the fallback is counted as failed, not as retried)."""
    ok = [True] * len(attempts) if status is None else [str(s) in ("converged", "acceptable") for s in status]
    return int(sum(1 for a, good in zip(attempts, ok) if good and _fell_back(str(a))))


def _fell_back(attempts: str) -> bool:
    """Whether a landing's attempts (joined with ";") went past its first path: a homotopy step, or
    the warm start after the continuation lost its branch ("fallback"). Continuation steps and
    audit entries do not count."""
    return any(x.startswith("homotopy") or x == "fallback" for x in attempts.split(";"))


# columns of the landing table that are wall-clock data (not reproducible): left out of the CSV
_TIMING_COLUMNS = ("wall_seconds",)


def run_classify(landings_h5: str | os.PathLike, reference_json: str | os.PathLike, out_csv: str | os.PathLike,
                 out_json: str | os.PathLike, *, threshold: float, confidence: float, variant: str = "base",
                 solve_source: str | None = None, log: Log = _stamp) -> dict:
    """Classify every landing (peak ACL per knee; injury prone if either exceeds ``threshold`` N;
    failed solves excluded explicitly) and write the table (CSV) and a summary (JSON: counts,
    injury-prone fraction with its Clopper-Pearson interval, converged / acceptable / failed /
    retried counts (retried: solved only after the homotopy fallback), every failed landing with
    its index, status, IPOPT return status and attempts (``failed_landings``), the reference's
    status, and which variant's solves were analysed)."""
    from .study.certify import certify_summary
    from .study.classify import classify, numerical_bounds, summary
    from .study.store import content_hash, read_landings
    df = read_landings(landings_h5)
    c = classify(df, threshold)
    s = summary(df, threshold, confidence)
    ref = _read_json(reference_json)
    failed = df[~c["included"].to_numpy(bool)]
    s.update({"variant": variant, "landings_from_variant": solve_source or variant,
              "n_retried": count_retried(df["attempts"], df["status"]),
              "failed_landings": [{"index": int(r["index"]), "status": str(r["status"]),
                                   "return_status": str(r["return_status"]), "attempts": str(r["attempts"])}
                                  for _, r in failed.iterrows()],
              "status_counts": {str(k): int(v) for k, v in df["status"].value_counts().sort_index().items()},
              "return_status_counts": {str(k): int(v) for k, v in
                                       df["return_status"].value_counts().sort_index().items()},
              "iterations_total": int(df["iterations"].clip(lower=0).sum()),
              "reference_status": ref["status"], "reference_return_status": ref["return_status"],
              "synthetic_recording": bool(ref.get("synthetic_recording", False)),
              "landings_content_sha256": content_hash(landings_h5)})
    s.update(_audit_fields(df, threshold, confidence, log))
    s.update(numerical_bounds(c, s.get("audit_class_differs_indices", []), confidence))
    s.update(certify_summary(df, threshold, confidence, s.get("audit_class_differs_indices", [])))
    log(_numerical_line(s))
    log(_certify_line(s))
    tab = c.drop(columns=[k for k in _TIMING_COLUMNS if k in c])
    _write_csv(tab, out_csv)
    _write_json(out_json, s)
    log(f"{s['n_total']} landings: {s['n_converged']} converged, {s['n_acceptable']} acceptable, "
        f"{s['n_failed']} failed, {s['n_retried']} retried; {s['n_injury_prone']} of {s['n_included']} included "
        f"injury prone (> {threshold:g} N)")
    return s


def _numerical_line(s: Mapping) -> str:
    """One log line: the injury-prone fraction with its sampling interval and numerical bounds."""
    head = (f"injury prone {100 * s['fraction']:.1f} % ({100 * s['confidence']:.0f} % CI "
            f"{100 * s['ci_low']:.1f}-{100 * s['ci_high']:.1f} %)")
    src = "mesh refinement" if s["numerical_error_estimated"] else "no mesh-error estimate (ocp.refinement off)"
    return (f"{head}; numerical bounds {100 * s['fraction_numerical_low']:.1f}-{100 * s['fraction_numerical_high']:.1f} % "
            f"({s['n_numerically_uncertain']} landings within their numerical error of the threshold, "
            f"{s['n_uncertain_from_audit']} more from the audit; {src})")


def _certify_line(s: Mapping) -> str:
    """One log line: what certification did, and the fraction before it (both intervals)."""
    if not s["n_certified"]:
        return "certification: no landing certified (study.certify off, or none in the band)"
    return (f"certification: {s['n_certified']} landings certified, {s['n_certify_other_solution']} reported "
            f"from another start (lower J2), class changed on {s['n_certify_class_changed']} "
            f"{s['certify_class_changed_indices']}, {s['n_certify_ties']} ties; before certification "
            f"{s['certify_before_n_injury_prone']} of {s['certify_before_n_included']} injury prone, "
            f"{100 * s['certify_before_fraction']:.1f} % (CI {100 * s['certify_before_ci_low']:.1f}-"
            f"{100 * s['certify_before_ci_high']:.1f} %, numerical bounds "
            f"{100 * s['certify_before_fraction_numerical_low']:.1f}-"
            f"{100 * s['certify_before_fraction_numerical_high']:.1f} %)")


def _audit_fields(df, threshold: float, confidence: float, log: Log) -> dict:
    """The classification-stability audit's summary fields (:func:`skiacl.study.audit.audit_summary`)
    from the audit entries in the landings' attempts, and one log line."""
    from .study.audit import audit_records, audit_summary
    a = audit_summary(audit_records(df, threshold), confidence)
    if a["audit_n"]:
        log(f"audit: {a['audit_n']} landings from {', '.join(a['audit_starts']) or 'no other start'}; class of the "
            f"branch solution differs from the lowest-J2 start's on {a['audit_class_differs']} of "
            f"{a['audit_n_compared']} ({100 * a['audit_class_differs_fraction']:.0f} %, "
            f"{100 * confidence:.0f} % CI {100 * a['audit_class_differs_ci_low']:.0f}-"
            f"{100 * a['audit_class_differs_ci_high']:.0f} %); branch solution not the lowest J2 on "
            f"{a['audit_branch_not_lowest_j2']} (median excess {100 * a['audit_j2_excess_median']:.1f} %, "
            f"max {100 * a['audit_j2_excess_max']:.1f} %)")
    else:
        log("audit: no audited landings (study.audit selects none)")
    return a


def read_classification(path: str | os.PathLike):
    """The classification table written by :func:`run_classify` as a DataFrame."""
    import pandas as pd
    df = pd.read_csv(path, float_precision="round_trip")
    df["peak_leg"] = df["peak_leg"].astype(object).where(df["peak_leg"].notna(), None)
    for col in ("included", "injury_prone", "certified", "certify_tie", "numerically_uncertain", "mesh_converged"):
        if col not in df:
            continue
        df[col] = df[col].astype(bool)
    for col in ("status", "return_status", "attempts"):
        df[col] = df[col].fillna("").astype(str)
    return df


def run_statistics(classification_csv: str | os.PathLike, recording_json: str | os.PathLike,
                   outdir: str | os.PathLike, *, digits: int = 1, log: Log = _stamp) -> dict:
    """Posture variables at IGC, Table 1 (medians and quartiles per group, Mann-Whitney U) and
    Table 2 (Spearman against the peak ACL force) as CSV, Markdown and LaTeX in ``outdir``."""
    from .study.stats import exclusion_note, write_tables
    df = read_classification(classification_csv)
    synthetic = bool(_read_json(recording_json).get("synthetic", False))
    pre = "SYNTHETIC demonstration data, not a finding. " if synthetic else ""
    captions = {"table1": pre + "Posture at initial ground contact (deg): median [Q1, Q3] of the injury-prone "
                                "and non-injury-prone landings, Mann-Whitney U test.",
                "table2": pre + "Spearman rank correlation of the posture at initial ground contact with the "
                                "peak ACL force."}
    paths = write_tables(df, outdir, digits=int(digits), captions=captions)
    log(exclusion_note(df))
    if "certified" in df and df["certified"].astype(bool).any():
        cert = df[df["certified"].astype(bool)]
        log(f"the tables use the certified solution of {len(cert)} landings near the threshold (the lowest J2 "
            f"over the audit's starts): indices {', '.join(map(str, cert['index'].astype(int)))}")
    log(f"wrote {', '.join(sorted(paths))} to {outdir}")
    return paths


# ----------------------------------------------------------------------------- figures
def _figure_context(recording_json) -> tuple[bool, str]:
    synthetic = bool(_read_json(recording_json).get("synthetic", False))
    return synthetic, (SYNTHETIC_NOTE if synthetic else "")


def _save(fig, out_pdf: str | os.PathLike, caption_txt: str | os.PathLike, text: str, dpi: int, log: Log) -> None:
    from .study.figures import save_figure
    base = Path(out_pdf).with_suffix("")
    pdf, png = save_figure(fig, base, dpi=int(dpi))
    write_text_atomic(caption_txt, text + "\n")
    log(f"wrote {pdf}, {png} and the caption {caption_txt}")


def _finite(d: Mapping) -> dict:
    import math
    return {k: v for k, v in d.items() if v is not None and not (isinstance(v, float) and not math.isfinite(v))}


def run_fig_model(recording_json, out_pdf, caption_txt, cfg: Mapping, *, dpi: int = 150,
                  left_offset: Sequence[float] = (0.0, 0.0), log: Log = _stamp) -> None:
    """Figure 1: the model as a stick figure at the recording's posture at touchdown (straight
    skis, lowest point on the snow): an illustration of the model that does not depend on how well
    a solve converged. ``cfg`` needs the recording, ocp and model keys (:func:`reference_config`)."""
    import numpy as np

    from .ocp.settings import POSTURE
    from .study.figures import caption, fig_model
    from .study.posture import points_at_posture
    synthetic, note = _figure_context(recording_json)
    rec = _load_recording(cfg)
    td = float(rec.touchdown_time)
    angles = {name: float(np.interp(td, rec.time, rec.angles[name].to_numpy())) for name in POSTURE}
    model = _model(cfg)
    pts = points_at_posture(model, angles)
    slope = float(np.degrees(model.slope))
    fig = fig_model(pts, model.point_names, slope, caption_note=note, left_offset=tuple(left_offset))
    n_seg = sum(1 for p in model.point_names if p.startswith("ski_r_")) - 1
    numbers = {"slope_deg": slope}
    if n_seg > 0:
        numbers["n_ski_segments"] = n_seg
    text = caption("model", synthetic, **numbers)
    text += f" Posture: the recording at touchdown ({td:.3f} s), straight skis."
    _save(fig, out_pdf, caption_txt, text, dpi, log)


def run_fig_peak_histograms(classification_csv, summary_json, recording_json, out_pdf, caption_txt, *,
                            threshold: float, bins: int = 30, dpi: int = 150, log: Log = _stamp) -> None:
    """Figure 2: histograms of the peak ACL forces of the right and the left knee."""
    from .study.figures import caption, fig_peak_histograms
    synthetic, note = _figure_context(recording_json)
    df = read_classification(classification_csv)
    s = _read_json(summary_json)
    fig = fig_peak_histograms(df, float(threshold), caption_note=note, bins=int(bins))
    keys = ("n_included", "n_total", "n_failed", "n_injury_prone", "fraction", "ci_low", "ci_high", "confidence")
    numbers = _finite({k: s.get(k) for k in keys})
    if not all(k in numbers for k in ("fraction", "ci_low", "ci_high")):
        for k in ("n_injury_prone", "fraction", "ci_low", "ci_high", "confidence"):
            numbers.pop(k, None)
    numbers["threshold"] = float(threshold)
    if "fraction_numerical_low" in s and "fraction" in numbers:  # summaries written before 0.5.0 lack them
        numbers.update(fraction_numerical_low=float(s["fraction_numerical_low"]),
                       fraction_numerical_high=float(s["fraction_numerical_high"]),
                       n_uncertain_total=int(s["n_numerically_uncertain"]) + int(s["n_uncertain_from_audit"]),
                       n_uncertain_from_audit=int(s["n_uncertain_from_audit"]))
        if s.get("numerical_error_estimated"):
            numbers["n_numerically_uncertain"] = int(s["n_numerically_uncertain"])
        else:
            numbers["no_mesh_error"] = True
    if s.get("n_certified") and "fraction" in numbers:
        numbers.update(n_certified=int(s["n_certified"]), n_certify_class_changed=int(s["n_certify_class_changed"]),
                       n_certify_ties=int(s["n_certify_ties"]),
                       certify_before_fraction=float(s["certify_before_fraction"]),
                       certify_before_fraction_numerical_low=float(s["certify_before_fraction_numerical_low"]),
                       certify_before_fraction_numerical_high=float(s["certify_before_fraction_numerical_high"]))
    _save(fig, out_pdf, caption_txt, caption("peak_histograms", synthetic, **numbers), dpi, log)


def run_fig_posture_boxplots(classification_csv, recording_json, out_pdf, caption_txt, *, threshold: float,
                             dpi: int = 150, log: Log = _stamp) -> None:
    """Figure 3a/b: posture at IGC per group (box plots)."""
    from .study.figures import caption, fig_posture_boxplots
    synthetic, note = _figure_context(recording_json)
    df = read_classification(classification_csv)
    inc = df[df["included"]]
    fig = fig_posture_boxplots(df, caption_note=note)
    numbers = {"n_injury_prone": int(inc["injury_prone"].sum()), "n_non_injury_prone": int((~inc["injury_prone"]).sum()),
               "threshold": float(threshold)}
    _save(fig, out_pdf, caption_txt, caption("posture_boxplots", synthetic, **numbers), dpi, log)


def run_medoids(classification_csv, out_json, *, log: Log = _stamp) -> dict:
    """Each group's medoid landing (:mod:`skiacl.study.medoid`: nearest the group's median IGC
    posture in SD units) with the group's medians and SDs, written as JSON
    (``{group: {index, distance, n_candidates, peak_leg, posture, median, sd, variables}}``)."""
    from .study.medoid import medoid_summary
    s = medoid_summary(read_classification(classification_csv))
    _write_json(out_json, s)
    log("medoid landings: " + ", ".join(f"{g} {v['index']} (of {v['n_candidates']})" for g, v in s.items()))
    return s


def medoid_caption_numbers(medoids: Mapping) -> dict:
    """Caption numbers of Fig. 3c/d from a medoids.json mapping: ``index_<group>``,
    ``distance_<group>``, ``n_<group>``, or ``no_<group>`` for a group without a landing."""
    out: dict = {}
    for g, m in medoids.items():
        if m.get("index") is None:
            out[f"no_{g}"] = True
        else:
            out.update({f"index_{g}": int(m["index"]), f"distance_{g}": float(m["distance"]),
                        f"n_{g}": int(m["n_candidates"])})
    return out


def medoid_panels(medoids: Mapping, landings_h5, model, log: Log = _stamp) -> dict:
    """The panels of Fig. 3c/d (:func:`skiacl.study.figures.fig_medoid_stick_figures`): per group of
    a medoids.json mapping, ``None`` or the medoid's stick-figure points (2, P) (m, slope frame)
    at its IGC time, its states in ``landings_h5`` interpolated there, with index, peak leg and
    posture."""
    import numpy as np

    from .study.animate import state_at
    from .study.store import read_landings, read_trajectory
    df = read_landings(landings_h5)
    panels: dict = {}
    for g, m in medoids.items():
        if m.get("index") is None:
            panels[g] = None
            continue
        idx = int(m["index"])
        tr = read_trajectory(landings_h5, idx)
        td = float(df.loc[df["index"] == idx, "touchdown"].iloc[0])
        pts = np.array(model.points(state_at(tr["t"], tr["X"], td)), dtype=float)
        panels[g] = {"points": pts, "index": idx, "peak_leg": m["peak_leg"], "posture": m["posture"], "igc_s": td}
        log(f"{g}: landing {idx} at IGC {td:.4f} s, lowest point {pts[1].min() * 1e3:.1f} mm from the snow")
    return panels


def run_fig_medoid_stick_figures(medoids_json, landings_h5, recording_json, out_pdf, caption_txt, cfg: Mapping, *,
                                 dpi: int = 150, log: Log = _stamp) -> None:
    """Figure 3c/d: each group's medoid landing at IGC from its stored state (the states of
    ``landings.h5`` interpolated at its IGC time, :func:`medoid_panels`), snow surface horizontal."""
    import numpy as np

    from .study.figures import caption, fig_medoid_stick_figures
    synthetic, note = _figure_context(recording_json)
    medoids = _read_json(medoids_json)
    model = _model(cfg)
    slope = float(np.degrees(model.slope))
    panels = medoid_panels(medoids, landings_h5, model, log=log)
    fig = fig_medoid_stick_figures(panels, model.point_names, caption_note=note, slope_deg=slope,
                                   horizontal_snow=True)
    text = caption("medoid_stick_figures", synthetic, slope_deg=slope, **medoid_caption_numbers(medoids))
    _save(fig, out_pdf, caption_txt, text, dpi, log)


def reference_acl_figure(reference_h5, threshold: float, caption_note: str = ""):
    """``(figure, analysis)``: the reference's ACL forces with exactly its stored peaks annotated
    (``peak_acl`` and ``peak_time_after_igc`` of ``reference.h5``, taken from IGC on) and the time
    before contact shaded (:func:`skiacl.study.figures.fig_reference_acl`)."""
    from .ocp.io import load_reference
    from .study.figures import fig_reference_acl
    ref = load_reference(reference_h5)
    a = ref.final.analysis  # the refined solve when OP_ref was refined
    fig = fig_reference_acl(ref.final.t, a.acl, float(a.touchdown), float(threshold), caption_note=caption_note,
                            peak_acl=a.peak_acl, peak_time_after_igc=a.peak_time_after_igc)
    return fig, a


def run_fig_reference_acl(reference_h5, reference_json, recording_json, out_pdf, caption_txt, *,
                          threshold: float, dpi: int = 150, log: Log = _stamp) -> None:
    """The reference landing's ACL forces against time after initial ground contact
    (:func:`reference_acl_figure`), its caption with the same stored peaks."""
    from .study.figures import caption
    synthetic, note = _figure_context(recording_json)
    s = _read_json(reference_json)
    fig, a = reference_acl_figure(reference_h5, threshold, note)
    numbers = _finite({"peak_r": float(a.peak_acl[0]), "time_r": float(a.peak_time_after_igc[0]),
                       "peak_l": float(a.peak_acl[1]), "time_l": float(a.peak_time_after_igc[1]),
                       "threshold": float(threshold),
                       "landing_height": (s.get("landing_height_solution") or {}).get("landing_height_m"),
                       "recording_landing_height": s.get("landing_height_m")})
    rf = s.get("refinement") or {}
    if rf.get("final_level", 0) > 0:
        lv = rf["levels"][rf["final_level"]]
        numbers.update(_finite({"refined_step_ms": 1e3 * float(lv["fine_step"]), "refined_level": int(rf["final_level"]),
                                "error_r": float(rf["peak_acl_error_n"]["r"]),
                                "error_l": float(rf["peak_acl_error_n"]["l"])}))
        if not rf.get("converged"):
            numbers["not_converged"] = True
    if not all(k in numbers for k in ("peak_r", "time_r", "peak_l", "time_l")):
        for k in ("peak_r", "time_r", "peak_l", "time_l"):
            numbers.pop(k, None)
    text = caption("reference_acl", synthetic, **numbers)
    if s.get("status") not in ("converged", "acceptable"):
        text += f" The reference solve did NOT converge (status {s.get('status')}, {s.get('return_status')})."
    _save(fig, out_pdf, caption_txt, text, dpi, log)


def run_animation(out, source: str, recording_json, caption_txt, cfg: Mapping, *, reference_h5=None,
                  landings_h5=None, medoids_json=None, threshold: float, fps: float = 15.0, duration: float = 6.0,
                  force_scale: float = 0.25, dpi: int = 80, start: float | None = None, end: float | None = None,
                  html=None, log: Log = _stamp) -> dict:
    """Animate a landing (:func:`skiacl.study.animate.animate_landing`) to ``out`` (.gif or .mp4)
    and write its caption: ``source`` is ``reference`` or ``op_per_0`` (from ``reference_h5``),
    ``landing_<k>`` (global index k, from ``landings_h5``) or ``medoid_<group>`` (that group's
    medoid from ``medoids_json``, solved in ``landings_h5``). A group without a landing gets a
    one-frame animation that says so. ``cfg`` needs the model keys (:func:`reference_config` or the
    figure rules' model params); ``start``/``end`` (s) limit the solution-time window; ``html``,
    if given, is a self-contained page playing the animation above its caption (the report's view)."""
    import numpy as np

    from .study import animate as A
    from .study.figures import caption
    synthetic, note = _figure_context(recording_json)
    model = _model(cfg)
    slope = float(np.degrees(model.slope))
    numbers: dict = {"slope_deg": slope, "force_scale": float(force_scale), "threshold": float(threshold)}
    if source in ("reference", "op_per_0"):
        motion = A.motion_from_reference(reference_h5, source, model)
        numbers["what_" + source] = True
    elif source.startswith("landing_") and source[len("landing_"):].isdigit():
        k = int(source[len("landing_"):])
        motion = A.motion_from_landings(landings_h5, k)
        numbers.update(landing=k)
    elif source.startswith("medoid_"):
        group = source[len("medoid_"):]
        m = _read_json(medoids_json).get(group)
        if m is None:
            raise ValueError(f"{medoids_json}: no group {group!r}")
        numbers["group_name"] = group.replace("_", "-")
        if m.get("index") is None:
            summary = A.placeholder_animation(out, f"No {group.replace('_', '-')} landing: nothing to animate",
                                              caption_note=note, dpi=int(dpi))
            text = caption("animation_placeholder", synthetic, group_name=numbers["group_name"])
            write_text_atomic(caption_txt, text + "\n")
            if html is not None:
                A.html_viewer(out, html, title=f"{group.replace('_', '-')} medoid: no landing", caption=text)
            log(A.describe(summary))
            return summary
        numbers.update(index=int(m["index"]), n_candidates=int(m["n_candidates"]))
        motion = A.motion_from_landings(landings_h5, int(m["index"]),
                                        label=f"landing {int(m['index'])} (medoid, {group.replace('_', '-')})")
    else:
        raise ValueError(f"unknown animation source {source!r}: reference, op_per_0, landing_<index> or "
                         "medoid_<group>")
    summary = A.animate_landing(motion, model, out, threshold=float(threshold), fps=float(fps),
                                duration=float(duration), force_scale=float(force_scale), dpi=int(dpi),
                                caption_note=note, start=start, end=end)
    numbers.update(_finite({"peak_r": summary["peak_acl_n"]["r"], "time_r": summary["peak_time_after_igc_s"]["r"],
                            "peak_l": summary["peak_acl_n"]["l"], "time_l": summary["peak_time_after_igc_s"]["l"]}))
    if not all(k in numbers for k in ("peak_r", "time_r", "peak_l", "time_l")):
        for k in ("peak_r", "time_r", "peak_l", "time_l"):
            numbers.pop(k, None)
    numbers.update(frames=summary["frames"], fps=float(fps), slow_motion=summary["slow_motion"])
    text = caption("animation", synthetic, **numbers)
    write_text_atomic(caption_txt, text + "\n")
    if html is not None:
        A.html_viewer(out, html, title=("SYNTHETIC: " if synthetic else "") + motion.label, caption=text)
    log(A.describe(summary))
    return summary


def run_fig_convergence(classification_csv, recording_json, out_pdf, caption_txt, *, confidence: float = 0.95,
                        dpi: int = 150, log: Log = _stamp) -> None:
    """Monte Carlo convergence: the running injury-prone fraction with its Clopper-Pearson interval
    against the number of landings included, in the seeded order (``skiacl.study.convergence``)."""
    from .study.convergence import convergence_caption, fig_convergence, running_fraction
    synthetic, note = _figure_context(recording_json)
    table = running_fraction(read_classification(classification_csv), float(confidence))
    fig = fig_convergence(table, caption_note=note, confidence=float(confidence))
    _save(fig, out_pdf, caption_txt, convergence_caption(synthetic, table, float(confidence)), dpi, log)


def run_sweep(summary_jsons: Sequence[str | os.PathLike], variants: Sequence[str], descriptions: Sequence[str],
              recording_json, out_csv, out_md, out_pdf, caption_txt, *, dpi: int = 150, log: Log = _stamp) -> None:
    """Compare the injury-prone fraction across the sweep's variants (table and figure)."""
    from .study.classify import sweep_table
    from .study.figures import caption, fig_sweep
    from .study.stats import to_markdown
    if len(summary_jsons) != len(variants) or len(variants) != len(descriptions):
        raise ValueError("run_sweep: one summary and one description per variant")
    sums = {}
    for v, p in zip(variants, summary_jsons):
        s = _read_json(p)
        for k in ("fraction", "ci_low", "ci_high"):  # JSON null (no included landing) -> NaN
            s[k] = float("nan") if s.get(k) is None else float(s[k])
        sums[v] = s
    tab = sweep_table(sums)
    tab.insert(1, "description", list(descriptions))
    keep = ["variant", "description", "n_total", "n_included", "n_failed", "n_retried", "n_injury_prone",
            "fraction", "ci_low", "ci_high", "threshold", "confidence", "reference_status"]
    tab = tab[[c for c in keep if c in tab]]
    synthetic, note = _figure_context(recording_json)
    write_text_atomic(out_csv, tab.to_csv(index=False, float_format="%.10g"))
    write_text_atomic(out_md, to_markdown(tab))
    fig = fig_sweep(tab, caption_note=note)
    first = next(iter(sums.values()))
    text = caption("sweep", synthetic, threshold=float(first["threshold"]), confidence=float(first["confidence"]))
    _save(fig, out_pdf, caption_txt, text, dpi, log)
    log(f"sweep of {len(variants)} variants written to {out_csv}, {out_md}")


# ----------------------------------------------------------------------------- export
def run_export_medoids(out_dir: str | os.PathLike, landings_h5: str | os.PathLike,
                       classification_csv: str | os.PathLike, *, recording_json: str | os.PathLike | None = None,
                       mot_preset: str | None = "gait2392", log: Log = _stamp) -> dict:
    """Export each group's medoid landing (``skiacl.study.medoid.medoid_landings`` on the
    classification) as OpenSim ``.sto`` (Moco style) and ``.mot`` (``mot_preset``'s names) with
    side-cars into ``out_dir`` (``skiacl.study.export``), plus ``index.json``. The side-cars'
    ``synthetic`` flag comes from the recording summary ``recording_json`` (SYNTHETIC if absent)."""
    from .study.export import export_medoids
    from .study.medoid import medoid_landings
    medoids = medoid_landings(read_classification(classification_csv))
    synthetic = bool(_read_json(recording_json).get("synthetic", True)) if recording_json else None
    return export_medoids(out_dir, landings_h5, medoids, mot_preset=mot_preset, synthetic=synthetic, log=log)


def run_coherence(reference_h5, recording_json, out_json, cfg: Mapping, *, threshold: float,
                  log: Log = _stamp) -> dict:
    """OP_ref and OP_per(0) side by side (:mod:`skiacl.study.coherence`): touchdown, landing
    height from the solution beside the recording's, IGC posture, peak ACL per knee with every
    term at the peak, J2, state difference, flight-phase tracking, saturated muscles, class."""
    from .ocp.io import load_reference
    from .study.coherence import coherence, coherence_lines
    rec = _read_json(recording_json)
    ref = load_reference(reference_h5)
    c = coherence(_model(cfg), ref, float(threshold), rec.get("landing_height_m"))
    c["synthetic_recording"] = bool(rec.get("synthetic"))
    _write_json(out_json, c)
    for line in coherence_lines(c):
        log(line)
    return c


def run_fig_acl_decomposition(reference_h5, landings_h5, medoids_json, recording_json, out_pdf, caption_txt,
                              cfg: Mapping, *, threshold: float, dpi: int = 150, log: Log = _stamp) -> None:
    """Every term of the ACL model over time for OP_ref, OP_per(0) and each group's medoid
    landing (:mod:`skiacl.study.fig_acl`), knee with the larger peak."""
    import numpy as np

    from .model.acl import SHEAR_TERMS, peak_breakdown, trajectory_terms
    from .ocp.io import load_reference
    from .study.fig_acl import dominant_knee, fig_acl_decomposition
    from .study.store import read_landings, read_trajectory
    synthetic, note = _figure_context(recording_json)
    model = _model(cfg)
    ref = load_reference(reference_h5)
    fr = ref.final  # the refined solve when OP_ref was refined
    panels = [("OP_ref (tracking)", trajectory_terms(model, fr.t, fr.X), float(fr.analysis.touchdown))]
    if ref.base is not None:
        tb = ref.record.t[ref.k1:]
        from .ocp.problems import analyse
        from .ocp.collocation import Mesh
        an = analyse(model, Mesh(float(tb[0]), np.diff(tb)), ref.base.X, ref.settings.touchdown_threshold)
        panels.append(("OP_per(0) (unperturbed)", trajectory_terms(model, tb, ref.base.X), float(an.touchdown)))
    med = _read_json(medoids_json)
    table = read_landings(landings_h5).set_index("index")
    for group, m in med.items():
        if m.get("index") is None:
            continue
        tr = read_trajectory(landings_h5, int(m["index"]))
        td = float(table.loc[int(m["index"]), "touchdown"])
        panels.append((f"landing {int(m['index'])} ({group.replace('_', ' ')} medoid)",
                       trajectory_terms(model, tr["t"], tr["X"]), td))
    fig = fig_acl_decomposition(panels, float(threshold), caption_note=note)
    lines = []
    for title, s, td in panels:
        side = dominant_knee(s, td)
        b = peak_breakdown(s, side, td)
        terms = ", ".join(f"{k.replace('_shear', '')} {b['contribution_' + k]:.0f}" for k in SHEAR_TERMS)
        lines.append(f"{title}: {'right' if side == 'r' else 'left'} knee peak {b['acl']:.0f} N at "
                     f"{1e3 * (b['time'] - td):.0f} ms after IGC, knee {b['knee_flexion']:.0f} deg, quadriceps "
                     f"{b['f_quad']:.0f} N; contributions (N): {terms}.")
    text = ((("SYNTHETIC DEMONSTRATION: computed from a synthetic landing recording, not from measured data. ")
             if synthetic else "") +
            "ACL-force decomposition: each term of the sagittal knee model (shear term / cos of the ACL "
            "elevation angle) against time after IGC (shaded: before IGC), the muscle forces and plateau "
            "compression behind them, and the knee flexion; dashed: the threshold of "
            f"{float(threshold):.0f} N. " + " ".join(lines))
    _save(fig, out_pdf, caption_txt, text, dpi, log)


def run_fig_sensitivity(sensitivity_json, out_pdf, caption_txt, *, synthetic: bool, dpi: int = 150,
                        log: Log = _stamp) -> None:
    """Tornado chart of ``bench/results/sensitivity.json`` (:func:`skiacl.study.sensitivity.fig_tornado`)."""
    from .study.sensitivity import fig_tornado
    res = _read_json(sensitivity_json)
    fig = fig_tornado(res, caption_note="SYNTHETIC demonstration recording" if synthetic else "")
    top = ", ".join(f"{r['key']} ({r['low']['value']}: {r['low'].get('max', float('nan')):.0f} N, "
                    f"{r['high']['value']}: {r['high'].get('max', float('nan')):.0f} N)"
                    for r in res["parameters"][:5])
    text = ((("SYNTHETIC DEMONSTRATION: computed from a synthetic landing recording. ") if synthetic else "") +
            f"Peak ACL force of OP_per(0) (baseline {res['baseline']['max']:.0f} N, larger knee) over the "
            f"[estimate] parameter ranges ({res.get('mesh_step_s', float('nan')) * 1e3:.0f} ms mesh); the five "
            f"largest swings: {top}.")
    _save(fig, out_pdf, caption_txt, text, dpi, log)
