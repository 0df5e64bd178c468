"""Rules of ``workflow/rules/figures.smk``: the paper's figures from the merged results
(``fig_model``, ``fig_peak_histograms``, ``fig_posture_boxplots``, ``fig_medoid_stick_figures``,
``fig_reference_acl``, ``fig_convergence``); plus :func:`save_outputs`, how every figure job
writes its figure and caption."""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..data import load_validated
from ..fileio import write_text_atomic
from ..figures.animate import state_at
from ..figures.captions import SYNTHETIC_NOTE, caption, convergence_caption
from ..figures.convergence import fig_convergence
from ..figures.kit import save_figure
from ..figures.model import fig_model
from ..figures.reference import fig_reference_acl
from ..figures.study import fig_medoid_stick_figures, fig_peak_histograms, fig_posture_boxplots
from ..model import SkierModel
from ..ocp.io import load_reference
from ..ocp.records import OK_STATUS
from ..ocp.settings import POSTURE
from ..study.convergence import running_fraction
from ..study.posture import points_at_posture
from ..study.store import read_landings, read_trajectory
from .analysis import read_classification
from .environment import Log, read_json, stamp
from .provenance import figure_metadata

__all__ = ["save_outputs", "finite", "run_fig_model", "run_fig_peak_histograms", "run_fig_posture_boxplots",
           "medoid_caption_numbers", "medoid_panels", "run_fig_medoid_stick_figures", "reference_acl_figure",
           "run_fig_reference_acl", "run_fig_convergence"]


def figure_context(recording_json) -> tuple[bool, str]:
    """``(synthetic, note)`` for a figure from the recording summary: the recording's synthetic
    flag and the note every figure of a synthetic recording carries (:data:`SYNTHETIC_NOTE`)."""
    synthetic = bool(read_json(recording_json).get("synthetic", False))
    return synthetic, (SYNTHETIC_NOTE if synthetic else "")


def save_outputs(fig, out_pdf: str | os.PathLike, caption_txt: str | os.PathLike, text: str, dpi: int,
                 log: Log) -> None:
    """Save a job's figure as ``out_pdf`` and the PNG beside it (:func:`skiacl.figures.kit.save_figure`, ``dpi``; the
    software version and git commit in their metadata) and its caption ``text`` as ``caption_txt``."""
    base = Path(out_pdf).with_suffix("")
    pdf, png = save_figure(fig, base, dpi=int(dpi), creator=figure_metadata()["creator"])
    write_text_atomic(caption_txt, text + "\n")
    log(f"wrote {pdf}, {png} and the caption {caption_txt}")


def finite(d: Mapping) -> dict:
    """``d`` without its None and non-finite float values (caption numbers that exist)."""
    return {k: v for k, v in d.items() if v is not None and not (isinstance(v, float) and not math.isfinite(v))}


def run_fig_model(recording_json, recording_h5, out_pdf, caption_txt, cfg: Mapping, *, dpi: int = 150,
                  left_offset: Sequence[float] = (0.0, 0.0), log: Log = stamp) -> None:
    """Figure 1: the model as a stick figure at the recording's posture at touchdown (straight
    skis, lowest point on the snow): an illustration of the model that does not depend on how well
    a solve converged. ``recording_h5`` is the validated recording (rule recording); ``cfg`` needs
    the model keys (:func:`skiacl.variants.reference_config`)."""
    synthetic, note = figure_context(recording_json)
    rec = load_validated(recording_h5)
    td = float(rec.touchdown_time)
    angles = {name: float(np.interp(td, rec.time, rec.angles[name].to_numpy())) for name in POSTURE}
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    pts = points_at_posture(model, angles)
    slope = float(np.degrees(model.slope))
    fig = fig_model(pts, model.point_names, slope, caption_note=note, left_offset=tuple(left_offset))
    n_seg = sum(1 for p in model.point_names if p.startswith("ski_r_")) - 1
    numbers = {"slope_deg": slope}
    if n_seg > 0:
        numbers["n_ski_segments"] = n_seg
    text = caption("model", synthetic, **numbers)
    text += f" Posture: the recording at touchdown ({td:.3f} s), straight skis."
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)


def run_fig_peak_histograms(classification_csv, summary_json, recording_json, out_pdf, caption_txt, *,
                            acl_threshold_n: float, bins: int = 30, dpi: int = 150, log: Log = stamp) -> None:
    """Figure 2: histograms of the peak ACL forces of the right and the left knee."""
    synthetic, note = figure_context(recording_json)
    df = read_classification(classification_csv)
    s = read_json(summary_json)
    fig = fig_peak_histograms(df, float(acl_threshold_n), caption_note=note, bins=int(bins))
    keys = ("n_included", "n_total", "n_failed", "n_injury_prone", "fraction", "ci_low", "ci_high", "confidence")
    numbers = finite({k: s.get(k) for k in keys})
    if not all(k in numbers for k in ("fraction", "ci_low", "ci_high")):
        for k in ("n_injury_prone", "fraction", "ci_low", "ci_high", "confidence"):
            numbers.pop(k, None)
    numbers["threshold"] = float(acl_threshold_n)
    if "fraction_numerical_low" in s and "fraction" in numbers:  # older summaries lack the numerical bounds
        numbers.update(fraction_numerical_low=float(s["fraction_numerical_low"]),
                       fraction_numerical_high=float(s["fraction_numerical_high"]),
                       n_uncertain_total=int(s["n_numerically_uncertain"]) + int(s["n_uncertain_from_audit"]),
                       n_uncertain_from_audit=int(s["n_uncertain_from_audit"]))
        if s.get("n_failed_in_bounds"):  # failed landings counted both ways (study.certify.failed)
            causes = s.get("failed_causes") or []
            numbers.update(n_failed_in_bounds=int(s["n_failed_in_bounds"]),
                           failed_causes=", ".join(f"landing {c['index']}: {c['cause']}" for c in causes) or "causes not given")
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
    save_outputs(fig, out_pdf, caption_txt, caption("peak_histograms", synthetic, **numbers), dpi, log)


def run_fig_posture_boxplots(classification_csv, recording_json, out_pdf, caption_txt, *, acl_threshold_n: float,
                             dpi: int = 150, log: Log = stamp) -> None:
    """Figure 3a/b: posture at IGC per group (box plots)."""
    synthetic, note = figure_context(recording_json)
    df = read_classification(classification_csv)
    inc = df[df["included"]]
    fig = fig_posture_boxplots(df, caption_note=note)
    numbers = {"n_injury_prone": int(inc["injury_prone"].sum()), "n_non_injury_prone": int((~inc["injury_prone"]).sum()),
               "threshold": float(acl_threshold_n)}
    if "numerically_uncertain" in inc:
        u = inc["numerically_uncertain"]
        numbers.update(n_uncertain_injury_prone=int((u & inc["injury_prone"]).sum()),
                       n_uncertain_non_injury_prone=int((u & ~inc["injury_prone"]).sum()))
    save_outputs(fig, out_pdf, caption_txt, caption("posture_boxplots", synthetic, **numbers), dpi, log)


def medoid_caption_numbers(medoids: Mapping) -> dict:
    """Caption numbers of Fig. 3c/d from a medoids.json mapping: ``index_<group>``,
    ``distance_<group>``, ``n_<group>``, ``peak_<group>`` and ``error_<group>`` (N, where known),
    ``uncertain_<group>`` (its class could flip), or ``no_<group>`` for a group without a landing."""
    out: dict = {}
    for g, m in medoids.items():
        if m.get("index") is None:
            out[f"no_{g}"] = True
        else:
            out.update({f"index_{g}": int(m["index"]), f"distance_{g}": float(m["distance"]),
                        f"n_{g}": int(m["n_candidates"])})
            if m.get("peak_acl_max") is not None:
                out[f"peak_{g}"] = float(m["peak_acl_max"])
                if m.get("peak_acl_error") is not None:
                    out[f"error_{g}"] = float(m["peak_acl_error"])
            if m.get("numerically_uncertain"):
                out[f"uncertain_{g}"] = True
    return out


def medoid_panels(medoids: Mapping, landings_h5, model, log: Log = stamp) -> dict:
    """The panels of Fig. 3c/d (:func:`skiacl.figures.study.fig_medoid_stick_figures`): per group of
    a medoids.json mapping, ``None`` or the medoid's stick-figure points (2, P) (m, slope frame)
    at its IGC time, its states in ``landings_h5`` interpolated there, with index, peak leg and
    posture."""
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
                                 dpi: int = 150, log: Log = stamp) -> None:
    """Figure 3c/d: each group's medoid landing at IGC from its stored state (the states of
    ``landings.h5`` interpolated at its IGC time, :func:`medoid_panels`), snow surface horizontal."""
    synthetic, note = figure_context(recording_json)
    medoids = read_json(medoids_json)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    slope = float(np.degrees(model.slope))
    panels = medoid_panels(medoids, landings_h5, model, log=log)
    fig = fig_medoid_stick_figures(panels, model.point_names, caption_note=note, slope_deg=slope,
                                   horizontal_snow=True)
    text = caption("medoid_stick_figures", synthetic, slope_deg=slope, **medoid_caption_numbers(medoids))
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)


def reference_acl_figure(reference_h5, acl_threshold_n: float, caption_note: str = ""):
    """``(figure, analysis)``: the reference's ACL forces with exactly its stored peaks annotated
    (``peak_acl`` and ``peak_time_after_igc`` of ``reference.h5``, taken from IGC on) and the time
    before contact shaded (:func:`skiacl.figures.reference.fig_reference_acl`)."""
    ref = load_reference(reference_h5)
    a = ref.final.analysis  # the refined solve when OP_ref was refined
    fig = fig_reference_acl(ref.final.t, a.acl, float(a.touchdown), float(acl_threshold_n), caption_note=caption_note,
                            peak_acl=a.peak_acl, peak_time_after_igc=a.peak_time_after_igc)
    return fig, a


def run_fig_reference_acl(reference_h5, reference_json, recording_json, out_pdf, caption_txt, *,
                          acl_threshold_n: float, dpi: int = 150, log: Log = stamp) -> None:
    """The reference landing's ACL forces against time after initial ground contact
    (:func:`reference_acl_figure`), its caption with the same stored peaks."""
    synthetic, note = figure_context(recording_json)
    s = read_json(reference_json)
    fig, a = reference_acl_figure(reference_h5, acl_threshold_n, note)
    numbers = finite({"peak_r": float(a.peak_acl[0]), "time_r": float(a.peak_time_after_igc[0]),
                      "peak_l": float(a.peak_acl[1]), "time_l": float(a.peak_time_after_igc[1]),
                      "threshold": float(acl_threshold_n),
                      "landing_height": (s.get("landing_height_solution") or {}).get("landing_height_m"),
                      "recording_landing_height": s.get("landing_height_m")})
    rf = s.get("refinement") or {}
    if rf.get("final_level", 0) > 0:
        lv = rf["levels"][rf["final_level"]]
        numbers.update(finite({"refined_step_ms": 1e3 * float(lv["fine_step"]), "refined_level": int(rf["final_level"]),
                               "error_r": float(rf["peak_acl_error_n"]["r"]),
                               "error_l": float(rf["peak_acl_error_n"]["l"])}))
        if not rf.get("converged"):
            numbers["not_converged"] = True
    if not all(k in numbers for k in ("peak_r", "time_r", "peak_l", "time_l")):
        for k in ("peak_r", "time_r", "peak_l", "time_l"):
            numbers.pop(k, None)
    text = caption("reference_acl", synthetic, **numbers)
    if s.get("status") not in OK_STATUS:
        text += f" The reference solve did NOT converge (status {s.get('status')}, {s.get('return_status')})."
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)


def run_fig_convergence(classification_csv, recording_json, out_pdf, caption_txt, *, confidence: float = 0.95,
                        summary_json=None, dpi: int = 150, log: Log = stamp) -> None:
    """Monte Carlo convergence: the running injury-prone fraction with its Clopper-Pearson interval
    against m, the first m landings in the seeded order (``skiacl.study.convergence``),
    and, given the classify job's ``summary_json``, its running numerical bounds (the landings of
    its ``numerically_uncertain_indices``)."""
    synthetic, note = figure_context(recording_json)
    summ = read_json(summary_json) if summary_json is not None else {}
    unc, failed = summ.get("numerically_uncertain_indices", []), summ.get("failed_in_bounds_indices", [])
    table = running_fraction(read_classification(classification_csv), float(confidence), uncertain=unc, failed=failed)
    fig = fig_convergence(table, caption_note=note, confidence=float(confidence))
    save_outputs(fig, out_pdf, caption_txt, convergence_caption(synthetic, table, float(confidence)), dpi, log)
