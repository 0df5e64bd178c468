"""Coherence of the study's two unperturbed landings: OP_ref (tracking) against OP_per(0).

Every perturbed landing is a perturbation of OP_per(0), the unperturbed landing solved with
OP_per's objective from OP_ref's state at t1. If OP_per(0) is already injury prone, so are most
perturbed landings, whatever the perturbation; if OP_ref does not reproduce the recording, its
"IGC posture" is not the recorded one. This module puts the two side by side, with the quantities
that explain the difference: touchdown time and landing height from the solution, IGC posture,
peak ACL force per knee with every term of the ACL model at the peak (:mod:`skiacl.model.acl`),
J2, the state difference, the tracking error of OP_ref in flight, and the muscles that saturate.
Units: s, m, m/s, deg, N.
"""
from __future__ import annotations

from typing import Mapping

import casadi as ca
import numpy as np

from ..model.acl import SHEAR_TERMS, peak_breakdown, trajectory_terms
from ..ocp.analysis import analyse, coordinate_of, landing_height
from ..ocp.collocation import Mesh
from ..ocp.objectives import activation_cost
from ..ocp.settings import POSTURE, TRACKED

#: Activation above which a muscle counts as saturated (the solver cannot ask it for more force).
SATURATION = 0.95


def mean_squared_activation(model, t: np.ndarray, X: np.ndarray, w_mus: float = 1.0) -> float:
    """J2 of a trajectory (nodes ``t``, s; states ``X``, (nx, N + 1)) on any stretch of it:
    OP_per's cost as the solver evaluates it (:func:`skiacl.ocp.objectives.activation_cost`,
    w_mus / (M T) * integral of sum_i a_i^2 dt by the midpoint rule (1))."""
    X = np.asarray(X, dtype=float)
    h = np.diff(np.asarray(t, dtype=float))
    Xm = 0.5 * (X[:, :-1] + X[:, 1:])
    return float(activation_cost(model, w_mus, ca.DM(Xm), ca.DM(h / h.sum()).T))


def saturated_muscles(model, t: np.ndarray, X: np.ndarray, t_from: float, t_to: float,
                      level: float = SATURATION) -> dict:
    """Muscles whose activation reaches ``level`` on [t_from, t_to] (s): {name: max activation}."""
    a = X[2 * model.nq + model.nmus:]
    sel = (t >= t_from) & (t <= t_to)
    if not sel.any():
        return {}
    amax = a[:, sel].max(axis=1)
    return {name: float(v) for name, v in zip(model.muscle_names, amax) if v >= level}


def landing_summary(model, t: np.ndarray, X: np.ndarray, acl_threshold_n: float, touchdown_threshold: float,
                    w_mus: float = 1.0) -> dict:
    """Everything the coherence section reports about one solved landing (t: node times, s)."""
    mesh = Mesh(float(t[0]), np.diff(t))
    an = analyse(model, mesh, X, touchdown_threshold)
    td = an.touchdown
    series = trajectory_terms(model, t, X)
    peaks = {}
    for k, side in enumerate(("r", "l")):
        b = peak_breakdown(series, side, td if np.isfinite(td) else -np.inf)
        peaks[side] = {"peak_acl_n": float(an.peak_acl[k]), "time_after_igc_s": float(an.peak_time_after_igc[k]),
                       "knee_flexion_deg": b["knee_flexion"],
                       "terms_n": {name: b[name] for name in SHEAR_TERMS},
                       "contributions_n": {name: b[f"contribution_{name}"] for name in SHEAR_TERMS},
                       "shear_n": b["shear"], "compression_n": b["compression"],
                       "net_compression_n": b["net_compression"],
                       "muscle_forces_n": {"quadriceps": b["f_quad"], "patellar_tendon": b["f_pt"],
                                           "hamstrings": b["f_ham"], "gastrocnemius": b["f_gas"]},
                       "patellar_tendon_angle_deg": b["pt_angle"], "acl_elevation_deg": b["acl_angle"]}
    worst = max(an.peak_acl) if np.all(np.isfinite(an.peak_acl)) else float("nan")
    end = td + 0.2 if np.isfinite(td) else t[-1]
    return {"touchdown_s": float(td), **landing_height(model, X, t, td),
            "igc_posture_deg": {k: float(v) for k, v in an.igc_posture.items()},
            "peaks": peaks, "peak_acl_max_n": float(worst),
            "injury_prone": bool(np.isfinite(worst) and worst > acl_threshold_n),
            "j2": mean_squared_activation(model, t, X, w_mus),
            "saturated_muscles": saturated_muscles(model, t, X, td if np.isfinite(td) else t[0], end)}


def flight_tracking(t: np.ndarray, X: np.ndarray, model, data, sigma: Mapping[str, float]) -> dict:
    """OP_ref's RMS tracking error over the recorded flight phase [t0, recorded touchdown], per
    tracked coordinate, in its own unit (m, deg) and in units of its sigma."""
    sel = t <= data.touchdown_estimate + 1e-9
    out = {}
    for name in TRACKED:
        i = coordinate_of(model, name)
        e = X[i, sel] - data.at(name, t[sel])
        unit = 1.0 if name in ("hip_x", "hip_y") else 180.0 / np.pi
        rms = float(np.sqrt(np.mean(e ** 2)) * unit)
        sig = float(sigma[name]) if name in sigma else float(sigma[name.split("_")[0]])
        out[name] = {"rms": rms, "rms_sigma": rms / sig}
    return out


def coherence(model, ref, acl_threshold_n: float, recording_landing_height: float | None = None) -> dict:
    """OP_ref and OP_per(0) side by side (see the module docstring); ``ref`` is a
    :class:`skiacl.ocp.ReferenceSolution` with its ``base`` (OP_per(0)) when it was solved."""
    s = ref.settings
    rec = ref.final  # the reported OP_ref solve (the last refinement level's when refined)
    out = {"threshold_n": float(acl_threshold_n),
           "recording": {"touchdown_s": float(ref.data.touchdown_estimate),
                         "landing_height_m": recording_landing_height,
                         "synthetic": bool(ref.data.meta.get("synthetic", True))}}
    r = landing_summary(model, rec.t, rec.X, acl_threshold_n, s.touchdown_threshold, s.w_mus)
    steps = np.diff(rec.t)
    i_td = int(np.clip(np.searchsorted(rec.t, ref.data.touchdown_estimate) - 1, 0, steps.size - 1))
    r["touchdown_error_s"] = float(r["touchdown_s"] - ref.data.touchdown_estimate)
    r["touchdown_error_intervals"] = float(abs(r["touchdown_error_s"]) / steps[i_td])
    r["flight_tracking"] = flight_tracking(rec.t, rec.X, model, ref.data, s.sigma)
    r["rms_tracking_error"] = dict(ref.rms_error)
    t1 = ref.t1
    kf = int(np.argmin(np.abs(rec.t - t1)))  # t1 is a node of every level's mesh
    r["j2_from_t1"] = mean_squared_activation(model, rec.t[kf:], rec.X[:, kf:], s.w_mus)
    out["op_ref"] = r
    if ref.base is None:
        out["op_per_0"] = None
        out["op_per_0_failure"] = ref.base_failure
        return out
    k1 = ref.k1
    tb = ref.mesh.nodes[k1:]  # OP_per(0) lives on the study mesh, from the study states' t1
    X_study = ref.study_states()[0]
    b = landing_summary(model, tb, ref.base.X, acl_threshold_n, s.touchdown_threshold, s.w_mus)
    out["op_per_0"] = b
    diff = {}
    for name in TRACKED:
        i = coordinate_of(model, name)
        unit = 1.0 if name in ("hip_x", "hip_y") else 180.0 / np.pi
        diff[name] = float(np.sqrt(np.mean((ref.base.X[i] - X_study[i, k1:]) ** 2)) * unit)
    out["state_rms_difference"] = diff
    out["horizon_s"] = [float(t1), float(rec.t[-1])]
    out["posture"] = list(POSTURE)
    return out


def coherence_lines(c: Mapping) -> list[str]:
    """Plain-text summary lines of :func:`coherence` for logs and the report."""
    lines = []
    for key, label in (("op_ref", "OP_ref"), ("op_per_0", "OP_per(0)")):
        d = c.get(key)
        if not d:
            lines.append(f"{label}: not solved ({c.get('op_per_0_failure', '')})")
            continue
        pk = d["peaks"]
        cls = "injury prone" if d["injury_prone"] else "non-injury prone"
        lines.append(f"{label}: touchdown {d['touchdown_s']:.3f} s, landing height {d['landing_height_m']:.2f} m "
                     f"(v_n {d['normal_velocity_m_s']:.2f} m/s), peak ACL R {pk['r']['peak_acl_n']:.0f} N at "
                     f"{1e3 * pk['r']['time_after_igc_s']:.0f} ms, L {pk['l']['peak_acl_n']:.0f} N at "
                     f"{1e3 * pk['l']['time_after_igc_s']:.0f} ms, J2 {d['j2']:.4g}: {cls}")
        for side in ("r", "l"):
            p = pk[side]
            terms = ", ".join(f"{k} {v:.0f}" for k, v in p["contributions_n"].items())
            lines.append(f"  {side}: knee {p['knee_flexion_deg']:.0f} deg, quadriceps {p['muscle_forces_n']['quadriceps']:.0f} N, "
                         f"compression {p['compression_n']:.0f} N; ACL-force contributions (N): {terms}")
        if d["saturated_muscles"]:
            lines.append("  saturated muscles (a >= 0.95 within 0.2 s of IGC): "
                         + ", ".join(f"{k} {v:.2f}" for k, v in d["saturated_muscles"].items()))
    return lines
