"""Rules of ``workflow/rules/reference.smk``: the recorded landing (``recording``) and OP_ref
(``reference``), Step 1 of the study."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import numpy as np

from ..config.provenance import provenance
from ..data import load_validated, save_validated
from ..fileio import sha256_file
from ..model import SkierModel
from ..ocp import OcpSettings, PerturbedProblem, TrackingData, solve_study_reference
from ..ocp.analysis import landing_height
from ..ocp.io import load_reference, save_reference
from ..ocp.records import replace_settings
from ..ocp.refine import RefinementSettings
from ..variants import load_configured_recording
from .environment import Log, read_json, stamp, write_json

__all__ = ["run_recording", "run_reference", "run_op_per_0", "refinement_summary", "unperturbed_figures"]


def run_recording(out_json: str | os.PathLike, out_h5: str | os.PathLike, cfg: Mapping, log: Log = stamp) -> dict:
    """Validate the configured recording (``skiacl.data.load_recording`` with the mesh step, the
    model's ranges of motion and the record length the ocp horizon needs), write it as validated
    (``out_h5``, :func:`skiacl.data.save_validated`: what the later jobs read) and a summary
    (``out_json``): file and hashes, sampling rate (Hz), duration (s), touchdown (s) and its
    source, synthetic flag."""
    path = Path(cfg["recording"]["path"])
    log(f"validating recording {path}")
    rec = load_configured_recording(cfg, log=log)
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
    save_validated(rec, out_h5)
    write_json(out_json, summary)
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


def unperturbed_figures(model, ref, log: Log = stamp, refine: bool = False) -> dict:
    """The reference's landing height from its own solution and OP_per(0)'s status, J2,
    touchdown, landing height, IGC posture and peak ACL per knee on the study mesh (for
    reference.json); with ``refine`` and ``ocp.refinement`` enabled also OP_per(0) refined like
    every landing to the last level (``op_per_0.refinement``: its levels, final peaks and their
    error bar; the ``op_per_0`` job's, :func:`run_op_per_0`, beside the shards)."""
    r = ref.record
    f = ref.final  # the reported OP_ref solve
    out = {"landing_height_solution": landing_height(model, f.X, f.t, float(f.analysis.touchdown))}
    if ref.base is None:
        out["op_per_0"] = {"status": "not solved", "reason": ref.base_failure}
        return out
    t = r.t[ref.k1:]
    an = ref.base_analysis(model)
    out["op_per_0"] = {"status": ref.base.status, "return_status": ref.base.return_status,
                       "iterations": int(ref.base.iterations), "j2": float(ref.base.objective),
                       "touchdown_s": float(an.touchdown), **landing_height(model, ref.base.X, t, an.touchdown),
                       "igc_posture_deg": {k: float(v) for k, v in an.igc_posture.items()},
                       "peak_acl_n": {"r": float(an.peak_acl[0]), "l": float(an.peak_acl[1])},
                       "peak_time_after_igc_s": {"r": float(an.peak_time_after_igc[0]),
                                                 "l": float(an.peak_time_after_igc[1])},
                       "starts": list(ref.base.starts)}
    if refine and RefinementSettings.from_dict(ref.settings.refinement).enabled:
        # refined from OP_per(0)'s own solution (the lowest J2 of its starts), whatever the study's branch starts from
        warm = replace_settings(ref.settings, warm_start_from="op_per_0")
        res = PerturbedProblem(model, ref, warm, log=log).solve(np.zeros(7), index=-1, settle=False)
        if res.refinement is not None:
            rs = refinement_summary(res.refinement)
            out["op_per_0"]["refinement"] = rs  # peak_acl_n and j2 above stay the study mesh's
            log(f"OP_per(0) refined: level {rs['final_level']}, peak ACL R {rs['peak_acl_n']['r']:.0f} N "
                f"+- {rs['peak_acl_error_n']['r']:.0f}, L {rs['peak_acl_n']['l']:.0f} N "
                f"+- {rs['peak_acl_error_n']['l']:.0f}, converged {rs['converged']}")
    return out


def run_reference(out_h5: str | os.PathLike, out_json: str | os.PathLike, recording_json: str | os.PathLike,
                  recording_h5: str | os.PathLike, cfg: Mapping, *, allow_failed: bool = False,
                  extra_provenance: Mapping | None = None, workers: int = 1, log: Log = stamp) -> dict:
    """Solve OP_ref on the validated recording (``recording_h5``, written by :func:`run_recording`)
    and save it (``skiacl.ocp.io.save_reference``: touchdown, IGC posture, t1, trajectories,
    provenance) plus a JSON summary. ``cfg`` is :func:`skiacl.variants.reference_config`. A
    reference that did not converge raises unless ``allow_failed``; the failed solution is then
    kept next to the output as ``<out>.failed.h5`` for inspection. OP_per(0)'s starts are solved
    in ``workers`` processes at once (the rule's threads; OP_ref itself is serial)."""
    rec_summary = read_json(recording_json)
    settings = OcpSettings.from_dict(cfg["ocp"])
    rec = load_validated(recording_h5)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = solve_study_reference(model, TrackingData.from_recording(rec), settings, log=log, base_workers=workers)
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
    summary.update(unperturbed_figures(model, ref, log=log))  # OP_per(0) refined: the op_per_0 job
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
    write_json(out_json, summary)
    log(f"wrote {out_h5} and {out_json}")
    return summary


def run_op_per_0(reference_h5: str | os.PathLike, out_json: str | os.PathLike, cfg: Mapping, *,
                 extra_provenance: Mapping | None = None, log: Log = stamp) -> dict:
    """OP_per(0), the unperturbed landing, refined like a landing through every level (never
    settled by an envelope) from the stored reference: its status, J2, peaks per knee on the study
    mesh and refined, with their error bar (``op_per_0.json``). A job of its own, so that it runs
    beside the shards instead of holding back every shard in the reference job. ``cfg`` is
    :func:`skiacl.variants.reference_config`."""
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = load_reference(reference_h5)
    out = unperturbed_figures(model, ref, log=log, refine=True)
    out["provenance"] = provenance(cfg, extra={"kind_of_run": "OP_per(0) refined", "model_hash": cfg["model_hash"],
                                               "reference_sha256": sha256_file(reference_h5),
                                               **dict(extra_provenance or {})})
    write_json(out_json, out)
    log(f"wrote {out_json}")
    return out
