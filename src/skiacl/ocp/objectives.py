"""The costs of the two problems, each written once.

J2 = w_mus/(M T) int sum a_i^2 dt over the M muscles' activations (:func:`activation_cost`),
OP_per's whole cost (:func:`per_objective`); OP_ref minimises J1 + J2 with
J1 = 1/(N T) int sum ((q_i - q_i,data)/sigma_i)^2 dt over the N tracked coordinates
(:func:`tracking_objective`). Both integrals by the midpoint rule (node states averaged over each
interval, quadrature weights h_k / (T - t0)); each returns the ``objective(X, U, P, mesh)`` that
:func:`skiacl.ocp.collocation.build_transcription` takes.
"""
from __future__ import annotations

import casadi as ca

from ..model import SkierModel
from .settings import OcpSettings

__all__ = ["activation_cost", "per_objective", "tracking_objective"]


def activation_cost(model: SkierModel, w_mus: float, Xm, w):
    """J2 of symbolic midpoint states ``Xm`` (nx, N) with quadrature weights ``w`` (1, N):
    ``w_mus`` times the mean squared activation over muscles and time."""
    ia = 2 * model.nq + model.nmus
    return w_mus * ca.sum2(ca.sum1(Xm[ia:, :] ** 2) * w) / model.nmus


def per_objective(model: SkierModel, s: OcpSettings):
    """OP_per's cost J2: the mean squared activation over muscles and time, times w_mus."""

    def objective(X, U, P, mesh_):
        Xm = 0.5 * (X[:, :-1] + X[:, 1:])
        wq = ca.DM(mesh_.weights).T
        j2 = activation_cost(model, s.w_mus, Xm, wq)
        return j2, [("J2", j2)]
    return objective


def tracking_objective(model: SkierModel, s: OcpSettings, idx: list, sig, ref_mid):
    """OP_ref's cost J1 + J2: the tracked coordinates ``idx`` (q rows) against the recording at
    the interval midpoints ``ref_mid`` (len(idx), N), each scaled by its ``sig``; plus J2."""

    def objective(X, U, P, mesh_):
        Xm = 0.5 * (X[:, :-1] + X[:, 1:])
        w = ca.DM(mesh_.weights).T
        err = (Xm[idx, :] - ca.DM(ref_mid)) / ca.repmat(ca.DM(sig), 1, mesh_.n)
        j1 = ca.sum2(ca.sum1(err ** 2) * w) / len(idx)
        j2 = activation_cost(model, s.w_mus, Xm, w)
        return j1 + j2, [("J1", j1), ("J2", j2)]
    return objective
