"""What a solved trajectory shows: ACL forces, touchdown / initial ground contact (IGC), the IGC
posture and the peaks (:func:`analyse`), the landing height, and the coordinate and ski-point
helpers the problems and guesses share."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import SkierModel
from .collocation import Mesh, midpoint_derivatives
from .settings import POSTURE

__all__ = ["Analysis", "analyse", "coordinate_of", "landing_height", "landing_peaks", "lowest_ski_point"]


def coordinate_of(model: SkierModel, name: str) -> int:
    """q index of a tracked coordinate name (hip_x, hip_y, trunk, hip_r, knee_r, ...)."""
    return model.coordinate_names.index(name)


@dataclass
class Analysis:
    """Quantities derived from a solved trajectory."""

    acl: np.ndarray  # (2, N) ACL force (N) at the interval midpoints, right and left
    binding_force: np.ndarray  # (2, N+1) normal force (N) on the binding segment at the nodes
    touchdown: float  # s, first time either binding segment force exceeds the threshold (nan if never)
    igc_posture: dict  # paper convention (deg) at initial ground contact
    peak_acl: np.ndarray  # (2,) N, largest ACL force from IGC on
    peak_time_after_igc: np.ndarray  # (2,) s


def analyse(model: SkierModel, mesh: Mesh, X: np.ndarray, touchdown_force_n: float) -> Analysis:
    """ACL forces, touchdown / initial ground contact (the first time a binding segment's normal
    force exceeds ``touchdown_force_n`` N), IGC posture and peaks of a trajectory."""
    Xm, Xd = midpoint_derivatives(X, mesh)
    acl = np.array(model.acl_forces.map(mesh.n)(Xm, Xd))
    fb = np.array(model.binding_normal_force.map(mesh.n + 1)(X))
    t = mesh.nodes
    td = np.nan
    above = np.max(fb, axis=0) > touchdown_force_n
    if above.any():
        k = int(np.argmax(above))
        if k == 0:
            td = t[0]
        else:
            f0, f1 = np.max(fb[:, k - 1]), np.max(fb[:, k])
            td = t[k - 1] + (touchdown_force_n - f0) / (f1 - f0) * mesh.steps[k - 1]
    if np.isfinite(td):
        q_igc = np.array([np.interp(td, t, X[i]) for i in range(model.nq)])
        posture = model.reporting_angles(q_igc)
    else:
        posture = {k: np.nan for k in POSTURE}
    peak, imax = landing_peaks(mesh.midpoints, acl, td)
    return Analysis(acl, fb, float(td), posture, peak, mesh.midpoints[imax] - td)


def landing_peaks(t_mid: np.ndarray, acl: np.ndarray, igc_time: float) -> tuple[np.ndarray, np.ndarray]:
    """The peak of each row of ``acl`` (N; rows over the intervals whose midpoints are ``t_mid``,
    s) over the intervals from IGC (``igc_time``, s) on, and the peaks' interval indices: the
    study's peak rule, used wherever a peak is taken. The peak is the landing's: before IGC the
    skier is in the air and the horizon's free initial muscle states produce transients that are
    not landing loads. All intervals count when ``igc_time`` is NaN or no midpoint lies at or
    after it. A NaN in a row's window gives a NaN peak (it is never skipped)."""
    acl = np.asarray(acl, dtype=float)
    t_mid = np.asarray(t_mid, dtype=float)
    window = t_mid >= igc_time if np.isfinite(igc_time) else np.ones(t_mid.size, bool)
    if not window.any():
        window = np.ones(t_mid.size, bool)
    imax = np.argmax(np.where(window[None, :], acl, -np.inf), axis=1)
    return acl[np.arange(acl.shape[0]), imax], imax


def landing_height(model: SkierModel, X: np.ndarray, t: np.ndarray, t_igc: float) -> dict:
    """Landing height of a solved trajectory from the centre of mass's velocity normal to the
    slope at initial ground contact ``t_igc`` (s), v_n: the equivalent drop height v_n^2 / (2 g)
    (the height of a drop onto level ground with the same impact velocity: Schindelwig et al.
    2015's equivalent landing height; the definition the paper's 1.29 m and the recordings'
    metadata use; docs/method/study.md, Step 1) and, beside it, v_n^2 / (2 g cos a), the fall height under the normal
    component of gravity. Returns {"normal_velocity_m_s", "landing_height_m",
    "landing_height_slope_normal_m"} (NaN without a touchdown)."""
    nan = float("nan")
    if not np.isfinite(t_igc):
        return {"normal_velocity_m_s": nan, "landing_height_m": nan, "landing_height_slope_normal_m": nan}
    x = np.array([np.interp(t_igc, t, row) for row in X])
    vn = float(np.array(model.center_of_mass(x)[1]).ravel()[1])
    return {"normal_velocity_m_s": vn, "landing_height_m": vn ** 2 / (2.0 * model.g),
            "landing_height_slope_normal_m": vn ** 2 / (2.0 * model.g * np.cos(model.slope))}


def lowest_ski_point(model: SkierModel, X: np.ndarray) -> np.ndarray:
    """Lowest y (m) of the ski points at every state column of X, as a (1, K) array."""
    P = np.array(model.points.map(X.shape[1])(X))  # (2, P*K), points of each column side by side
    npts = len(model.point_names)
    ys = P[1].reshape(X.shape[1], npts)
    ski = [i for i, n in enumerate(model.point_names) if n.startswith("ski_")]
    return np.min(ys[:, ski], axis=1)[None, :]
