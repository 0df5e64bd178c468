"""Rules of ``workflow/rules/coherence.smk``: why the unperturbed landings are (or are not) injury
prone. OP_ref and OP_per(0) side by side (``coherence``), the ACL-force decomposition
(``fig_acl_decomposition``) and the parameter sensitivity's tornado chart (``fig_sensitivity``)."""
from __future__ import annotations

from typing import Mapping

from ..figures.acl import dominant_knee, fig_acl_decomposition
from ..figures.captions import SYNTHETIC_NOTE, mark_synthetic
from ..figures.sensitivity import fig_tornado
from ..model import SkierModel
from ..model.acl import SHEAR_TERMS, peak_breakdown, trajectory_terms
from ..ocp.io import load_reference
from ..study.coherence import coherence, coherence_lines
from ..study.store import read_landings, read_trajectory
from .environment import Log, read_json, stamp, write_json
from .figures import figure_context, save_outputs

__all__ = ["run_coherence", "run_fig_acl_decomposition", "run_fig_sensitivity"]


def run_coherence(reference_h5, recording_json, out_json, cfg: Mapping, *, acl_threshold_n: float,
                  log: Log = stamp) -> dict:
    """OP_ref and OP_per(0) side by side (:mod:`skiacl.study.coherence`): touchdown, landing
    height from the solution beside the recording's, IGC posture, peak ACL per knee with every
    term at the peak, J2, state difference, flight-phase tracking, saturated muscles, class."""
    rec = read_json(recording_json)
    ref = load_reference(reference_h5)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    c = coherence(model, ref, float(acl_threshold_n), rec.get("landing_height_m"))
    c["synthetic_recording"] = bool(rec.get("synthetic"))
    write_json(out_json, c)
    for line in coherence_lines(c):
        log(line)
    return c


def run_fig_acl_decomposition(reference_h5, landings_h5, medoids_json, recording_json, out_pdf, caption_txt,
                              cfg: Mapping, *, acl_threshold_n: float, dpi: int = 150, log: Log = stamp) -> None:
    """Every term of the ACL model over time for OP_ref, OP_per(0) and each group's medoid
    landing (:mod:`skiacl.figures.acl`), knee with the larger peak."""
    synthetic, note = figure_context(recording_json)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = load_reference(reference_h5)
    fr = ref.final  # the refined solve when OP_ref was refined
    # each panel's mesh error of its peak per knee (N; None where the solve was not refined)
    ref_err = {"r": float(ref.refinement.peak_error[0]), "l": float(ref.refinement.peak_error[1])} \
        if ref.refinement is not None else None
    panels = [("OP_ref (tracking)", trajectory_terms(model, fr.t, fr.X), float(fr.analysis.touchdown), ref_err)]
    if ref.base is not None:
        tb = ref.record.t[ref.k1:]
        an = ref.base_analysis(model)
        panels.append(("OP_per(0) (unperturbed)", trajectory_terms(model, tb, ref.base.X), float(an.touchdown), None))
    med = read_json(medoids_json)
    table = read_landings(landings_h5).set_index("index")
    for group, m in med.items():
        if m.get("index") is None:
            continue
        tr = read_trajectory(landings_h5, int(m["index"]))
        row = table.loc[int(m["index"])]
        err = {k: float(row[f"peak_error_{k}"]) for k in ("r", "l")} if "peak_error_r" in row else None
        panels.append((f"landing {int(m['index'])} ({group.replace('_', ' ')} medoid)",
                       trajectory_terms(model, tr["t"], tr["X"]), float(row["touchdown"]), err))
    fig = fig_acl_decomposition([p[:3] for p in panels], float(acl_threshold_n), caption_note=note)
    lines = []
    for title, s, td, err in panels:
        side = dominant_knee(s, td)
        b = peak_breakdown(s, side, td)
        terms = ", ".join(f"{k.replace('_shear', '')} {b['contribution_' + k]:.0f}" for k in SHEAR_TERMS)
        e = err.get(side) if err else None
        pm = f" ± {e:.0f} (mesh error)" if e is not None and e == e else " (no mesh-error estimate)"
        lines.append(f"{title}: {'right' if side == 'r' else 'left'} knee peak {b['acl']:.0f} N{pm} at "
                     f"{1e3 * (b['time'] - td):.0f} ms after IGC, knee {b['knee_flexion']:.0f} deg, quadriceps "
                     f"{b['f_quad']:.0f} N; contributions (N): {terms}.")
    text = mark_synthetic(
        "ACL-force decomposition: each term of the sagittal knee model (shear term / cos of the ACL "
        "elevation angle) against time after IGC (shaded: before IGC), the muscle forces and plateau "
        "compression behind them, and the knee flexion; dashed: the threshold of "
        f"{float(acl_threshold_n):.0f} N. " + " ".join(lines), synthetic)
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)


def run_fig_sensitivity(sensitivity_json, out_pdf, caption_txt, *, synthetic: bool, dpi: int = 150,
                        log: Log = stamp) -> None:
    """Tornado chart of ``bench/results/sensitivity.json`` (:func:`skiacl.figures.sensitivity.fig_tornado`)."""
    res = read_json(sensitivity_json)
    fig = fig_tornado(res, caption_note=SYNTHETIC_NOTE if synthetic else "")
    top = ", ".join(f"{r['key']} ({r['low']['value']}: {r['low'].get('max', float('nan')):.0f} N, "
                    f"{r['high']['value']}: {r['high'].get('max', float('nan')):.0f} N)"
                    for r in res["parameters"][:5])
    text = mark_synthetic(
        f"Peak ACL force of OP_per(0) (baseline {res['baseline']['max']:.0f} N, larger knee) over the "
        f"[estimate] parameter ranges ({res.get('mesh_step_s', float('nan')) * 1e3:.0f} ms mesh); the five "
        f"largest swings: {top}.", synthetic)
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)
