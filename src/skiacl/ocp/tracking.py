"""OP_ref: tracking of the recorded landing.

Minimise J1 + J2 on [t0, T] (:func:`skiacl.ocp.objectives.tracking_objective`), J1 = 1/(N T) int
sum ((q_i - q_i,data)/sigma_i)^2 dt over the N tracked coordinates, J2 = w_mus/(M T) int sum
a_i^2 dt over the M = 16 muscles, subject to the dynamics, 0 <= u <= 1 and the hip position at t0
equal to the recording's. t1 (OP_per's start) is the node nearest touchdown - t1_before_touchdown
(:func:`t1_node`); the study's reference (refined, t1 aligned, OP_per(0) beside it) is built by
:mod:`skiacl.ocp.study_reference`.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..data.touchdown import window_tolerance
from ..model import SkierModel
from .analysis import Analysis, analyse, coordinate_of
from .collocation import Mesh, build_transcription, default_bounds
from .guesses import guess_from_data
from .objectives import tracking_objective
from .records import BaseSolution, SolveRecord, make_record, replace_settings
from .settings import POSTURE, TRACKED, OcpSettings
from .tracking_data import TrackingData

__all__ = ["TrackingData", "ReferenceSolution", "reference_mesh", "ballistic_hip_velocity", "solve_reference",
           "t1_node", "with_node", "resample_reference"]

Log = Callable[[str], None]


@dataclass
class ReferenceSolution:
    """OP_ref solved: the solve record plus touchdown, IGC, t1 and the tracking error."""

    record: SolveRecord
    mesh: Mesh
    touchdown: float
    t1: float
    k1: int  # node index of t1
    rms_error: dict  # per tracked coordinate, m or deg
    data: TrackingData
    settings: OcpSettings
    build_seconds: float
    base: "BaseSolution | None" = None  # OP_per(0), the warm start of every OP_per(eps)
    base_failure: str = ""  # why OP_per(0) could not be solved (then OP_per starts from the reference)
    refinement: object = None  # skiacl.ocp.refine.Refinement of OP_ref (ocp.refinement enabled), else None
    t1_alignment: dict = field(default_factory=dict)  # how t1 was placed (align_t1); {} when not aligned
    duals: tuple | None = None  # IPOPT's (lam_x, lam_g) of ``record`` (a later solve's warm start; not stored)

    @property
    def final(self) -> SolveRecord:
        """The OP_ref solve the study reports (peaks, figures): the last successful refinement
        level's, else ``record``."""
        rf = self.refinement
        return rf.record if (rf is not None and rf.final_level > 0 and rf.record is not None) else self.record

    def study_states(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, U) of OP_ref on the study mesh, the source of OP_per's boundary conditions (state
        and muscle states at t1, posture at T) and of its reference guess: the final solve's
        states at the study nodes (every study node is a node of a refined mesh, so they are
        its values there) and its excitations interpolated at the study midpoints; without a
        refinement, ``record``'s own. So a refined study's OP_per starts from the mesh-converged
        reference, not from the coarse solve's errors (up to 0.5 of a 20 ms step in touchdown)."""
        f = self.final
        if f is self.record:
            return self.record.X, self.record.U
        t, tm = self.mesh.nodes, self.mesh.midpoints
        k = np.clip(np.searchsorted(f.t, t - 1e-9), 0, f.t.size - 1)
        if np.max(np.abs(f.t[k] - t)) > 1e-9:  # pragma: no cover - refined meshes keep the study nodes
            raise ValueError("the refined OP_ref mesh lacks a study node")
        fm = 0.5 * (f.t[:-1] + f.t[1:])
        return f.X[:, k], np.array([np.interp(tm, fm, row) for row in f.U])

    def base_analysis(self, model: SkierModel) -> Analysis:
        """OP_per(0)'s :class:`~skiacl.ocp.analysis.Analysis` (ACL forces, IGC, peaks) on OP_per's
        horizon [t1, T], with the settings' touchdown force. The mesh is rebuilt from the study
        solve's node times from t1 on, ``Mesh(t[k1], diff(t[k1:]))``: the construction of
        reference.json's ``op_per_0`` figures (``mesh.sub(k1)`` differs from it in the last bits of
        the steps). ``ValueError`` without an OP_per(0) solution."""
        if self.base is None:
            raise ValueError(f"no OP_per(0) solution ({self.base_failure or 'not solved'})")
        t = self.record.t[self.k1:]
        return analyse(model, Mesh(float(t[0]), np.diff(t)), self.base.X, self.settings.touchdown_threshold)


def reference_mesh(data: TrackingData, s: OcpSettings) -> Mesh:
    """Mesh of OP_ref: from the recording start (or touchdown - before) to touchdown + after,
    step ``mesh_step``, refined to ``mesh_fine_step`` on the touchdown window."""
    td = data.touchdown_estimate
    t_start = data.time[0] if s.reference_before_touchdown is None else td - s.reference_before_touchdown
    t_start = max(t_start, data.time[0])
    t_end = td + s.reference_after_touchdown
    # load_recording accepts a record that ends within half a sample of the window: end on its last sample
    if t_end > data.time[-1] and t_end - data.time[-1] <= window_tolerance(data.time):
        t_end = float(data.time[-1])
    if t_end > data.time[-1] + 1e-9:
        raise ValueError(f"recording ends at {data.time[-1]:.3f} s, before the horizon end {t_end:.3f} s "
                         f"(touchdown {td:.3f} s + {s.reference_after_touchdown} s)")
    w0, w1 = s.mesh_fine_window
    return Mesh.graded(float(t_start), float(t_end), s.mesh_step, s.mesh_fine_step, td - w0, td + w1)


def ballistic_hip_velocity(model: SkierModel, data: TrackingData, t0: float) -> np.ndarray:
    """Hip velocity (m/s, slope frame) at ``t0`` from a least-squares ballistic fit of the whole
    recorded flight phase (every sample up to the touchdown estimate).

    In flight the body's centre of mass falls under gravity alone (drag along the slope changes
    the velocity by < 0.1 m/s over 0.15 s at racing speed); the hip is taken to move with it, which
    holds while the flight posture changes slowly. Fitting position and velocity with the known
    acceleration g (sin a, -cos a) uses every flight sample, so 1 cm of noise moves the fitted
    velocity by centimetres per second only, unlike a finite difference at t0.
    """
    t = data.time
    td = data.touchdown_estimate
    sel = t <= td + 1e-9
    if sel.sum() < 3 or t0 > td:
        raise ValueError(f"recording has {int(sel.sum())} samples before touchdown {td:.3f} s (OP_ref "
                         f"starts at {t0:.3f} s): too few to fit the flight path (need >= 3 before t0 <= touchdown)")
    tau = t[sel] - t0
    out = np.zeros(2)
    for i, name in enumerate(("hip_x", "hip_y")):
        y = data.values[name][sel] - 0.5 * model.gravity_vector[i] * tau ** 2
        A = np.vstack([np.ones_like(tau), tau]).T
        out[i] = np.linalg.lstsq(A, y, rcond=None)[0][1]
    return out


def solve_reference(model: SkierModel, data: TrackingData, s: OcpSettings, log: Log = print,
                    mesh: Mesh | None = None, start: tuple | None = None,
                    duals: tuple | None = None) -> ReferenceSolution:
    """Solve OP_ref by direct collocation and locate touchdown and t1 on the solution.

    ``mesh`` replaces :func:`reference_mesh` (a refinement level) and ``start`` = (X, U) the
    guess from the recording (the previous level's solution on this mesh). ``duals`` = (lam_x,
    lam_g) on this mesh (a refinement level's, interpolated with ``start``) makes the solve a
    primal-dual warm start with the ``ocp.ipopt_warm`` options over ``ocp.ipopt``.

    Boundary conditions at t0 (settings): the recorded hip position (the paper); with
    ``reference_initial_velocity: ballistic`` also the hip velocity of the recorded flight path
    (:func:`ballistic_hip_velocity`), so the simulated landing is as hard as the recorded one;
    with ``reference_muscle_steady_start`` every fibre length and activation constant over the
    first interval (lce' = 0, a' = 0: the muscles start in a steady state instead of a free
    transient that has no physical basis).
    """
    mesh = reference_mesh(data, s) if mesh is None else mesh
    names = list(TRACKED)
    idx = [coordinate_of(model, n) for n in names]
    sig = np.array([s.sigma_of(n) for n in names])
    ref_mid = np.array([data.at(n, mesh.midpoints) for n in names])
    objective = tracking_objective(model, s, idx, sig, ref_mid)

    pairs = None
    if s.reference_muscle_steady_start:
        pairs = [((r, 0), (r, 1)) for r in range(2 * model.nq, model.nx)]
    log(f"OP_ref: building NLP, {mesh.describe()}")
    tr = build_transcription(model, mesh, objective, ipopt_options=s.ipopt_options(warm=duals is not None),
                             derivatives=s.derivatives, codegen=s.codegen, log=log, equal_pairs=pairs)
    log(f"OP_ref: built in {tr.build_seconds:.1f} s ({tr.n_var} variables, {tr.n_con} constraints)")
    X0, U0 = guess_from_data(model, mesh, data, s.guess_cutoff_hz)
    if start is not None:  # a refinement level: the previous level's solution; t0's fixed values below
        X0[:, 1:], U0 = np.array(start[0], float)[:, 1:], np.array(start[1], float)
    lo, hi = default_bounds(model)
    xl = np.repeat(lo[:, None], mesh.n + 1, axis=1)
    xh = np.repeat(hi[:, None], mesh.n + 1, axis=1)
    for name in ("hip_x", "hip_y"):
        i = coordinate_of(model, name)
        xl[i, 0] = xh[i, 0] = data.at(name, np.array([mesh.t0]))[0]
    if s.reference_initial_velocity in ("ballistic", "state"):
        v0 = ballistic_hip_velocity(model, data, mesh.t0)
        xl[model.nq:model.nq + 2, 0] = xh[model.nq:model.nq + 2, 0] = v0
        X0[model.nq:model.nq + 2, 0] = v0
        log(f"OP_ref: hip velocity at t0 fixed to the recorded flight path's ({v0[0]:.2f}, {v0[1]:.2f}) m/s")
    if s.reference_initial_velocity == "state":
        # trunk and joint angles and their rates at t0 from the low-pass filtered recording (the
        # guess), so the centre of mass starts with the recorded velocity: with free joint rates
        # the solver swings the segments to slow the centre of mass down
        rows = [coordinate_of(model, n) for n in POSTURE]
        rows += [model.nq + i for i in rows]
        xl[rows, 0] = xh[rows, 0] = X0[rows, 0]
    if s.straight_skis_at_start:
        # In flight, well before touchdown, the unloaded skis are straight and at rest (their
        # bending modes decay within tens of ms); fixing this removes 32 nearly flat directions.
        ski = [i for i in range(9, model.nq)]
        xl[ski, 0] = xh[ski, 0] = 0.0
        xl[[model.nq + i for i in ski], 0] = xh[[model.nq + i for i in ski], 0] = 0.0
    if start is not None and duals is not None:  # a warm start: t0's free values from the solution too
        free = xl[:, 0] < xh[:, 0]
        X0[free, 0] = np.array(start[0], float)[free, 0]
    X0[:, 0] = np.clip(X0[:, 0], xl[:, 0], xh[:, 0])
    lbx, ubx = tr.bounds(xl, xh)
    z0 = np.clip(tr.pack(X0, U0), lbx, ubx)
    log("OP_ref: solving")
    lam_x0, lam_g0 = (None, None) if duals is None else duals
    sol = tr.solve(z0, lbx, ubx, lam_x0=lam_x0, lam_g0=lam_g0)
    rec = make_record(tr, sol, lbx, ubx, s.touchdown_threshold, [sol["stats"].get("return_status")])
    log(f"OP_ref: {rec.status} ({rec.return_status}) in {rec.iterations} iterations, {rec.wall_seconds:.1f} s, "
        f"objective {rec.objective:.4g}, max residual {rec.max_violation:.2e}")
    td = rec.analysis.touchdown
    if not np.isfinite(td):
        raise RuntimeError("OP_ref solution never touches down (binding segment force below threshold)")
    k1, _ = t1_node(mesh, td, s.t1_before_touchdown)
    rms = {}
    for n, i in zip(names, idx):
        e = rec.X[i] - data.at(n, mesh.nodes)
        scale = 1.0 if n in ("hip_x", "hip_y") else 180.0 / np.pi
        rms[n] = float(np.sqrt(np.mean(e ** 2)) * scale)
    return ReferenceSolution(rec, mesh, td, float(mesh.nodes[k1]), k1, rms, data, s, tr.build_seconds,
                             duals=(sol["lam_x"], sol["lam_g"]))


def t1_node(mesh: Mesh, touchdown: float, t1_before: float) -> tuple[int, float]:
    """(k1, target): the node of ``mesh`` nearest target = ``touchdown`` - ``t1_before`` (s), and
    that target. ``ValueError`` when the target lies before the mesh starts."""
    target = touchdown - t1_before
    if target < mesh.t0 - 1e-9:
        raise ValueError(f"t1 = touchdown {touchdown:.3f} s - {t1_before} s lies before the horizon start "
                         f"{mesh.t0:.3f} s: the recording must start earlier")
    return int(np.argmin(np.abs(mesh.nodes - target))), float(target)


def with_node(mesh: Mesh, t: float) -> Mesh:
    """``mesh`` with a node at ``t`` (s): the interval holding it split in two."""
    nodes = mesh.nodes
    if np.min(np.abs(nodes - t)) < 1e-12:
        return mesh
    k = int(np.searchsorted(nodes, t) - 1)
    if not 0 <= k < mesh.n:
        raise ValueError(f"t = {t:.4f} s lies outside the mesh [{nodes[0]:.4f}, {nodes[-1]:.4f}] s")
    steps = np.concatenate([mesh.steps[:k], [t - nodes[k], nodes[k + 1] - t], mesh.steps[k + 1:]])
    return Mesh(mesh.t0, steps)


def resample_reference(ref: ReferenceSolution, step: float) -> ReferenceSolution:
    """The reference restricted to OP_per's horizon [t1, T] on a uniform mesh of ``step`` seconds
    (states interpolated linearly at the nodes, excitations at the interval midpoints), so OP_per
    can be solved on another mesh from the same t1 state (mesh studies). ``(T - t1) / step`` must
    be a whole number; the OP_per(0) base is not carried over (it belongs to the old mesh)."""
    t1, t_end = ref.t1, float(ref.mesh.nodes[-1])
    n = int(round((t_end - t1) / step))
    if n < 2 or abs(n * step - (t_end - t1)) > 1e-9:
        raise ValueError(f"OP_per horizon {t_end - t1:.4f} s is not a whole number of {step} s steps")
    mesh = Mesh.uniform(t1, step, n)
    old = ref.final  # the refined solve when OP_ref was refined
    X = np.array([np.interp(mesh.nodes, old.t, row) for row in old.X])
    U = np.array([np.interp(mesh.midpoints, 0.5 * (old.t[:-1] + old.t[1:]), row) for row in old.U])
    rec = copy.copy(old)
    rec.t, rec.X, rec.U = mesh.nodes, X, U
    s = replace_settings(ref.settings, mesh_step=float(step), mesh_fine_step=None)
    return ReferenceSolution(rec, mesh, ref.touchdown, t1, 0, dict(ref.rms_error), ref.data, s,
                             ref.build_seconds, None)
