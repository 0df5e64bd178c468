"""Initial guesses: OP_ref's from the recording (:func:`guess_from_data`), with the filter and the
muscle equilibrium it uses."""
from __future__ import annotations

import numpy as np

from ..model import SkierModel
from .analysis import coordinate_of, lowest_ski_point
from .collocation import Mesh
from .settings import TRACKED
from .tracking_data import TrackingData

__all__ = ["lowpass", "equilibrium_fibre_lengths", "guess_from_data"]


def lowpass(t: np.ndarray, y: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Zero-lag 4th-order Butterworth low-pass (the usual filter for video kinematics)."""
    from scipy.signal import butter, filtfilt
    fs = 1.0 / float(np.mean(np.diff(t)))
    b, a = butter(2, cutoff_hz / (0.5 * fs))  # order 2, applied twice by filtfilt: 4th order
    return filtfilt(b, a, y, padtype="odd", padlen=min(len(y) - 1, 3 * max(len(a), len(b))))


def equilibrium_fibre_lengths(model: SkierModel, X: np.ndarray, iterations: int = 60) -> np.ndarray:
    """Fibre lengths (m) in isometric equilibrium (tendon force = CE + PEE force at zero fibre
    velocity) for the coordinates and activations in the state columns of X, by bisection on
    [0.1, 2.0] Lceopt."""
    nq, nm = model.nq, model.nmus
    rows = slice(2 * nq, 2 * nq + nm)
    lceopt = np.array([m.lceopt for m in model.muscles])[:, None]
    k = X.shape[1]
    f = model.residual.map(k)
    zero_xd = np.zeros_like(X)
    zero_u = np.zeros((model.nu, k))
    lo = np.repeat(0.1 * lceopt, k, axis=1)
    hi = np.repeat(2.0 * lceopt, k, axis=1)
    Xw = X.copy()
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        Xw[rows] = mid
        g = np.array(f(Xw, zero_xd, zero_u))[rows]
        # g > 0: tendon force exceeds the fibre's, the fibre must be longer
        lo = np.where(g > 0, mid, lo)
        hi = np.where(g > 0, hi, mid)
    return 0.5 * (lo + hi)


def guess_from_data(model: SkierModel, mesh: Mesh, data: TrackingData,
                    cutoff_hz: float = 8.0, activation: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Initial guess for OP_ref.

    Recorded coordinates low-pass filtered (so finite-difference velocities and accelerations are
    not dominated by measurement noise); the hip raised where the recording would push the skis
    deeper into the snow than the static penetration under body weight; straight skis; uniform
    activation and excitation ``activation``; fibre lengths in isometric equilibrium with it.
    """
    nq, nm = model.nq, model.nmus
    t = mesh.nodes
    # Work on the recording's own uniform time base (filters need uniform sampling), then
    # interpolate to the (possibly graded) mesh nodes.
    td = data.time
    Xd = np.zeros((model.nx, td.size))
    for name in TRACKED:
        Xd[coordinate_of(model, name)] = lowpass(td, data.values[name], cutoff_hz)
    X0 = Xd.copy()
    X0[1] = 0.0
    lowest = lowest_ski_point(model, X0)[0]
    n_contact = len(model.contact_points)
    static_depth = model.body_weight * np.cos(model.slope) / (model.snow.stiffness * n_contact)
    Xd[1] = lowpass(td, np.maximum(Xd[1], -lowest - static_depth), cutoff_hz)
    X = np.zeros((model.nx, mesh.n + 1))
    for i in range(nq):
        X[i] = np.interp(t, td, Xd[i])
    X[nq:2 * nq] = np.gradient(X[:nq], t, axis=1)
    X[2 * nq + nm:] = activation
    X[2 * nq:2 * nq + nm] = equilibrium_fibre_lengths(model, X)
    U = np.full((model.nu, mesh.n), activation)
    return X, U
