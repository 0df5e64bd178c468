"""OP_ref (tracking of the recorded landing) and OP_per (perturbed predictive landing).

OP_ref: minimise J1 + J2 on [t0, T], J1 = 1/(N T) int sum ((q_i - q_i,data)/sigma_i)^2 dt over the
N tracked coordinates, J2 = w_mus/(M T) int sum a_i^2 dt over the M = 16 muscles, subject to the
dynamics, 0 <= u <= 1 and the hip position at t0 equal to the recording's.

OP_per(eps): on [t1, T] (t1 = touchdown - 0.1 s of the reference) minimise J2 subject to the
dynamics, 0 <= u <= 1, posture(t1) = posture_ref(t1) + eps and posture(T) = posture_ref(T), the hip
position at t1 as in the reference and (configurable) the velocities, the ski shape and the muscle
states at t1 as in the reference. Posture = trunk angle and both legs' hip, knee, ankle angles.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from ..data.recording import window_tolerance
from ..model import SkierModel
from .collocation import (Mesh, Transcription, build_transcription, default_bounds, max_dynamics_violation,
                          midpoint_derivatives)
from .settings import POSTURE, TRACKED, OcpSettings, same_base_problem

Log = Callable[[str], None]


def coordinate_of(model: SkierModel, name: str) -> int:
    """q index of a tracked coordinate name (hip_x, hip_y, trunk, hip_r, knee_r, ...)."""
    return model.coordinate_names.index(name)


@dataclass
class TrackingData:
    """Recorded coordinates in the model's internal units (m, rad, gait2d signs) against time."""

    time: np.ndarray
    values: dict
    touchdown_estimate: float
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_recording(cls, rec) -> "TrackingData":
        """Tracking data from a :class:`skiacl.data.Recording` (converted to internal units)."""
        mc = rec.model_coordinates()
        values = {"hip_x": mc["hip_x"], "hip_y": mc["hip_y"], "trunk": mc["th_T"]}
        for side in ("r", "l"):
            for joint in ("hip", "knee", "ankle"):
                values[f"{joint}_{side}"] = mc[f"q_{joint}_{side}"]
        return cls(np.asarray(rec.time, float), values, float(rec.touchdown_time), dict(rec.meta))

    def at(self, name: str, t: np.ndarray) -> np.ndarray:
        """Linear interpolation of one coordinate at times ``t``."""
        return np.interp(t, self.time, self.values[name])


@dataclass
class Analysis:
    """Quantities derived from a solved trajectory."""

    acl: np.ndarray  # (2, N) ACL force (N) at the interval midpoints, right and left
    binding_force: np.ndarray  # (2, N+1) normal force (N) on the binding segment at the nodes
    touchdown: float  # s, first time either binding segment force exceeds the threshold (nan if never)
    igc_posture: dict  # paper convention (deg) at initial ground contact
    peak_acl: np.ndarray  # (2,) N, largest ACL force from IGC on
    peak_time_after_igc: np.ndarray  # (2,) s


def analyse(model: SkierModel, mesh: Mesh, X: np.ndarray, touchdown_threshold: float) -> Analysis:
    """ACL forces, touchdown / initial ground contact (the first time a binding segment's normal
    force exceeds ``touchdown_threshold`` N), IGC posture and peaks of a trajectory."""
    Xm, Xd = midpoint_derivatives(X, mesh)
    acl = np.array(model.acl_forces.map(mesh.n)(Xm, Xd))
    fb = np.array(model.binding_normal_force.map(mesh.n + 1)(X))
    t = mesh.nodes
    td = np.nan
    above = np.max(fb, axis=0) > touchdown_threshold
    if above.any():
        k = int(np.argmax(above))
        if k == 0:
            td = t[0]
        else:
            f0, f1 = np.max(fb[:, k - 1]), np.max(fb[:, k])
            td = t[k - 1] + (touchdown_threshold - f0) / (f1 - f0) * mesh.steps[k - 1]
    if np.isfinite(td):
        q_igc = np.array([np.interp(td, t, X[i]) for i in range(model.nq)])
        posture = model.reporting_angles(q_igc)
    else:
        posture = {k: np.nan for k in POSTURE}
    # The peak is the landing's: taken over the intervals from IGC on (the paper's loads are those of
    # the landing; before IGC the free initial muscle states of the horizon produce transients).
    window = mesh.midpoints >= td if np.isfinite(td) else np.ones(mesh.n, bool)
    if not window.any():
        window = np.ones(mesh.n, bool)
    masked = np.where(window[None, :], acl, -np.inf)
    imax = np.argmax(masked, axis=1)
    peak = acl[np.arange(2), imax]
    peak_t = mesh.midpoints[imax] - td
    return Analysis(acl, fb, float(td), posture, peak, peak_t)


def _ski_flat_hip_y(model: SkierModel, q: np.ndarray) -> float:
    """Hip height (m) that puts the lowest ski point of posture ``q`` on the snow surface."""
    x = np.zeros(model.nx)
    x[:model.nq] = q
    x[1] = 0.0
    return -float(np.min(np.array(model.points(x))[1, :]))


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
    lowest = _lowest_ski_point(model, X0)[0]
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


def _lowest_ski_point(model: SkierModel, X: np.ndarray) -> np.ndarray:
    """Lowest y (m) of the ski points at every state column of X, as a (1, K) array."""
    P = np.array(model.points.map(X.shape[1])(X))  # (2, P*K), points of each column side by side
    npts = len(model.point_names)
    ys = P[1].reshape(X.shape[1], npts)
    ski = [i for i, n in enumerate(model.point_names) if n.startswith("ski_")]
    return np.min(ys[:, ski], axis=1)[None, :]


def _status(stats: dict) -> str:
    rs = stats.get("return_status", "")
    if rs == "Solve_Succeeded":
        return "converged"
    if rs == "Solved_To_Acceptable_Level":
        return "acceptable"
    return "failed"


def _timing_split(stats: dict, wall: float) -> dict:
    """Seconds of one solve in NLP function evaluations (objective, constraints and their
    derivatives, from CasADi's statistics) and in the rest of IPOPT (mostly the linear solver)."""
    fn = sum(float(v) for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    return {"function_seconds": fn, "total_seconds": float(wall), "other_seconds": float(wall - fn)}


@dataclass
class SolveRecord:
    """What every solve returns: status, solver figures, trajectories and derived quantities."""

    status: str  # converged / acceptable / failed
    return_status: str  # IPOPT's return status
    iterations: int
    objective: float
    max_violation: float  # re-evaluated on the solution, scaled residual units
    bound_violation: float  # largest violation of the variable bounds
    wall_seconds: float
    timing: dict
    t: np.ndarray  # node times (s)
    X: np.ndarray
    U: np.ndarray
    analysis: Analysis
    attempts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Converged or acceptable, with the dynamics holding on re-check."""
        return self.status in ("converged", "acceptable")


def _record(tr: Transcription, sol: dict, lbx, ubx, touchdown_threshold: float, attempts: list) -> SolveRecord:
    X, U = tr.unpack(sol["z"])
    viol = max_dynamics_violation(tr.model, tr.mesh, X, U)
    bviol = float(max(np.max(lbx - sol["z"]), np.max(sol["z"] - ubx), 0.0))
    stats = sol["stats"]
    status = _status(stats)
    if status != "failed" and viol > 1e-4:
        status = "failed"
    return SolveRecord(status, str(stats.get("return_status", "")), int(stats.get("iter_count", -1)), sol["f"],
                       viol, bviol, sol["wall"], _timing_split(stats, sol["wall"]), tr.mesh.nodes, X, U,
                       analyse(tr.model, tr.mesh, X, touchdown_threshold), attempts)


# ---------------------------------------------------------------------------------- OP_ref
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


def landing_height(model: SkierModel, X: np.ndarray, t: np.ndarray, t_igc: float) -> dict:
    """Landing height of a solved trajectory from the centre of mass's velocity normal to the
    slope at initial ground contact ``t_igc`` (s), v_n: the equivalent drop height v_n^2 / (2 g)
    (the height of a drop onto level ground with the same impact velocity: Schindelwig et al.
    2015's equivalent landing height; the definition the paper's 1.29 m and the recordings'
    metadata use, data.md) and, beside it, v_n^2 / (2 g cos a), the fall height under the normal
    component of gravity. Returns {"normal_velocity_m_s", "landing_height_m",
    "landing_height_slope_normal_m"} (NaN without a touchdown)."""
    nan = float("nan")
    if not np.isfinite(t_igc):
        return {"normal_velocity_m_s": nan, "landing_height_m": nan, "landing_height_slope_normal_m": nan}
    x = np.array([np.interp(t_igc, t, row) for row in X])
    vn = float(np.array(model.center_of_mass(x)[1]).ravel()[1])
    return {"normal_velocity_m_s": vn, "landing_height_m": vn ** 2 / (2.0 * model.g),
            "landing_height_slope_normal_m": vn ** 2 / (2.0 * model.g * np.cos(model.slope))}


def solve_reference(model: SkierModel, data: TrackingData, s: OcpSettings, log: Log = print,
                    mesh: Mesh | None = None, start: tuple | None = None) -> ReferenceSolution:
    """Solve OP_ref by direct collocation and locate touchdown and t1 on the solution.

    ``mesh`` replaces :func:`reference_mesh` (a refinement level) and ``start`` = (X, U) the
    guess from the recording (the previous level's solution on this mesh).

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
    ia = 2 * model.nq + model.nmus

    def objective(X, U, P, mesh_):
        Xm = 0.5 * (X[:, :-1] + X[:, 1:])
        w = ca.DM(mesh_.weights).T
        err = (Xm[idx, :] - ca.DM(ref_mid)) / ca.repmat(ca.DM(sig), 1, mesh_.n)
        j1 = ca.sum2(ca.sum1(err ** 2) * w) / len(names)
        j2 = s.w_mus * ca.sum2(ca.sum1(Xm[ia:, :] ** 2) * w) / model.nmus
        return j1 + j2, [("J1", j1), ("J2", j2)]

    pairs = None
    if s.reference_muscle_steady_start:
        pairs = [((r, 0), (r, 1)) for r in range(2 * model.nq, model.nx)]
    log(f"OP_ref: building NLP, {mesh.describe()}")
    tr = build_transcription(model, mesh, objective, ipopt_options=s.ipopt_options(),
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
        # the solver swings the segments to slow the centre of mass down (version 0.3.0 and the
        # "ballistic" choice: normal CoM velocity -3.4 instead of -4.0 m/s at t0)
        rows = [coordinate_of(model, n) for n in POSTURE]
        rows += [model.nq + i for i in rows]
        xl[rows, 0] = xh[rows, 0] = X0[rows, 0]
    if s.straight_skis_at_start:
        # In flight, well before touchdown, the unloaded skis are straight and at rest (their
        # bending modes decay within tens of ms); fixing this removes 32 nearly flat directions.
        ski = [i for i in range(9, model.nq)]
        xl[ski, 0] = xh[ski, 0] = 0.0
        xl[[model.nq + i for i in ski], 0] = xh[[model.nq + i for i in ski], 0] = 0.0
    X0[:, 0] = np.clip(X0[:, 0], xl[:, 0], xh[:, 0])
    lbx, ubx = tr.bounds(xl, xh)
    z0 = np.clip(tr.pack(X0, U0), lbx, ubx)
    log("OP_ref: solving")
    sol = tr.solve(z0, lbx, ubx)
    rec = _record(tr, sol, lbx, ubx, s.touchdown_threshold, [sol["stats"].get("return_status")])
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
    return ReferenceSolution(rec, mesh, td, float(mesh.nodes[k1]), k1, rms, data, s, tr.build_seconds)


# ---------------------------------------------------------------------------------- OP_per
def _fade(t: np.ndarray, t_a: float, t_b: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth fade 1 -> 0 on [t_a, t_b] (1 - smoothstep, zero slope at both ends) and its time
    derivative (1/s); 1 before t_a, 0 after t_b."""
    s = np.clip((t - t_a) / (t_b - t_a), 0.0, 1.0)
    inside = (t > t_a) & (t < t_b)
    return 1.0 - s * s * (3.0 - 2.0 * s), np.where(inside, -6.0 * s * (1.0 - s) / (t_b - t_a), 0.0)


@dataclass
class LandingResult:
    """One perturbed landing: its perturbation (deg, POSTURE order) and its solve record."""

    index: int
    eps_deg: np.ndarray
    record: SolveRecord
    refinement: object = None  # skiacl.ocp.refine.Refinement (ocp.refinement enabled), else None
    certification: object = None  # skiacl.ocp.certify.Choice (the landing was certified), else None

    @property
    def final(self) -> SolveRecord:
        """The solve the landing reports: the last successful refinement level's, else ``record``."""
        rf = self.refinement
        return rf.record if (rf is not None and rf.final_level > 0 and rf.record is not None) else self.record

    @property
    def iterations(self) -> int:
        """Every IPOPT iteration of the landing: the study mesh's attempts and each refinement level."""
        rf = self.refinement
        extra = sum(max(0, int(lv.iterations)) for lv in rf.levels[1:]) if rf is not None else 0
        return int(self.record.iterations) + int(extra)


@dataclass
class BaseSolution:
    """OP_per(0): the unperturbed landing solved with OP_per's objective and boundary conditions.
    Every OP_per(eps) starts from its states X, excitations U and IPOPT multipliers (scaled
    decision variables of the OP_per transcription, so they fit only the same mesh)."""

    X: np.ndarray
    U: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    status: str
    return_status: str
    iterations: int
    objective: float
    wall_seconds: float
    sensitivity: object = None  # skiacl.ocp.continuation.Sensitivity: dz*/deps at this solution (or None)


def per_objective(model: SkierModel, s: OcpSettings):
    """OP_per's cost J2: the mean squared activation over muscles and time, times w_mus."""
    ia = 2 * model.nq + model.nmus

    def objective(X, U, P, mesh_):
        Xm = 0.5 * (X[:, :-1] + X[:, 1:])
        wq = ca.DM(mesh_.weights).T
        j2 = s.w_mus * ca.sum2(ca.sum1(Xm[ia:, :] ** 2) * wq) / model.nmus
        return j2, [("J2", j2)]
    return objective


def solve_base(model: SkierModel, ref: ReferenceSolution, s: OcpSettings | None = None,
               log: Log = print) -> BaseSolution:
    """Solve OP_per(0) from the reference (cold start, OP_per's IPOPT options). Raises if it does
    not converge: without it the study has no consistent warm start."""
    s = s or ref.settings
    cold = PerturbedProblem(model, ref, _replace(s, warm_start_from="reference",
                                                 continuation=dict(s.continuation, enabled=False)), log=log)
    X0, U0 = cold.guess(np.zeros(len(POSTURE)))
    t0 = time.perf_counter()
    xl, xh = cold.state_bounds(np.zeros(len(POSTURE)))
    lbx, ubx = cold.tr.bounds(xl, xh)
    sol = cold.tr.solve(np.clip(cold.tr.pack(X0, U0), lbx, ubx), lbx, ubx)
    rec = _record(cold.tr, sol, lbx, ubx, cold.s.touchdown_threshold, [sol["stats"].get("return_status")])
    wall = time.perf_counter() - t0
    log(f"OP_per(0): {rec.status} ({rec.return_status}) in {rec.iterations} iterations, {wall:.1f} s, "
        f"objective {rec.objective:.4g}")
    if not rec.ok:
        raise RuntimeError(f"OP_per(0) (the unperturbed landing with OP_per's objective) did not converge: "
                           f"{rec.return_status}; use ocp.warm_start_from: reference")
    base = BaseSolution(rec.X, rec.U, sol["lam_x"], sol["lam_g"], rec.status, rec.return_status,
                        rec.iterations, rec.objective, wall)
    from .continuation import sensitivity_or_none
    base.sensitivity = sensitivity_or_none(cold, base, log)
    return base


def t1_node(mesh: Mesh, touchdown: float, t1_before: float) -> tuple[int, float]:
    """(k1, target): the node of ``mesh`` nearest target = ``touchdown`` - ``t1_before`` (s), and
    that target. ``ValueError`` when the target lies before the mesh starts."""
    target = touchdown - t1_before
    if target < mesh.t0 - 1e-9:
        raise ValueError(f"t1 = touchdown {touchdown:.3f} s - {t1_before} s lies before the horizon start "
                         f"{mesh.t0:.3f} s: the recording must start earlier")
    return int(np.argmin(np.abs(mesh.nodes - target))), float(target)


def _place_t1(ref: ReferenceSolution, touchdown: float) -> tuple[int, float]:
    """:func:`t1_node` on OP_ref's study mesh with its settings' t1_before_touchdown."""
    return t1_node(ref.mesh, touchdown, ref.settings.t1_before_touchdown)


def _refined(model: SkierModel, data: TrackingData, ref: ReferenceSolution, log: Log) -> ReferenceSolution:
    """``ref`` with its refinement (``ocp.refinement`` enabled and OP_ref converged)."""
    from .refine import RefinementSettings, refine_reference
    r = RefinementSettings.from_dict(ref.settings.refinement)
    if r.enabled and ref.record.ok:
        ref.refinement = refine_reference(model, data, ref, r, log=log)
    return ref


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


def align_t1(model: SkierModel, data: TrackingData, ref: ReferenceSolution, log: Log = print,
             max_solves: int = 3) -> ReferenceSolution:
    """Place t1 ``t1_before_touchdown`` before OP_ref's touchdown, whatever the mesh step.

    t1 must be a node of the study mesh (OP_per starts there). The touchdown that defines it is
    the reported OP_ref's (the refined solve's with ``ocp.refinement``: a 20 ms mesh detects
    touchdown up to a step early). With ``t1_alignment: nearest_node`` t1 is the nearest node, up
    to half a step (10 ms at 20 ms) from its definition, so the perturbation time, and the flight
    left to OP_per, move with the mesh. With ``mesh`` (default), when that offset exceeds
    ``t1_alignment_tolerance`` a node is inserted into OP_ref's mesh at the target (the interval
    holding it split in two; OP_per's first interval is then the part after t1, shorter than a
    step) and OP_ref solved again there, warm-started from the last solution, and refined; the
    node is moved until the offset is within the tolerance or ``max_solves`` extra solves were
    spent. The horizon [t0, T] is the recording's, unchanged. ``t1_alignment`` records the
    touchdowns, the target, t1, the offset left and the number of extra solves."""
    s = ref.settings
    td = float(ref.final.analysis.touchdown)
    k1, target = _place_t1(ref, td)
    base_mesh = reference_mesh(data, s)  # the node is inserted into this, wherever it was before
    info = {"method": s.t1_alignment, "first_touchdown_s": td, "solves": 0}
    while (s.t1_alignment == "mesh" and ref.record.ok and info["solves"] < max_solves
           and abs(target - float(ref.mesh.nodes[k1])) > s.t1_alignment_tolerance):
        mesh = with_node(base_mesh, target)
        log(f"OP_ref: t1 would be {(float(ref.mesh.nodes[k1]) - target) * 1e3:+.2f} ms from touchdown {td:.4f} s - "
            f"{s.t1_before_touchdown} s; solving again with a node at {target:.4f} s")
        from .refine import transfer
        X0, U0, _, _ = transfer(ref.mesh, mesh, ref.record.X, ref.record.U)
        new = solve_reference(model, data, s, log=log, mesh=mesh, start=(X0, U0))
        info["solves"] += 1
        if not new.record.ok:
            log(f"warning: OP_ref with the node at t1: {new.record.status}; t1 stays the nearest node")
            break
        ref = _refined(model, data, new, log)
        td = float(ref.final.analysis.touchdown)
        k1, target = _place_t1(ref, td)
    ref.k1, ref.t1 = k1, float(ref.mesh.nodes[k1])
    info.update(touchdown_s=td, target_s=target, t1_s=ref.t1, residual_s=ref.t1 - target,
                first_step_s=float(ref.mesh.steps[k1]) if k1 < ref.mesh.n else None)
    ref.t1_alignment = info
    log(f"t1 {ref.t1:.4f} s: {info['residual_s'] * 1e3:+.2f} ms from touchdown {td:.4f} s - "
        f"{s.t1_before_touchdown} s ({s.t1_alignment}, {info['solves']} extra OP_ref solves)")
    return ref


def solve_study_reference(model: SkierModel, data: TrackingData, s: OcpSettings, log: Log = print) -> ReferenceSolution:
    """OP_ref (refined with ``ocp.refinement``, t1 placed by :func:`align_t1`), plus OP_per(0) as
    the study's warm start when ``warm_start_from`` is ``op_per_0`` and OP_ref converged (stored
    with the reference, so every shard starts from the same point)."""
    ref = _refined(model, data, solve_reference(model, data, s, log=log), log)
    if ref.record.ok:
        ref = align_t1(model, data, ref, log)
    if s.warm_start_from == "op_per_0" and ref.record.ok:
        try:
            ref.base = solve_base(model, ref, s, log=log)
        except RuntimeError as exc:  # the study falls back to the reference warm start
            ref.base_failure = str(exc)
            log(f"warning: {exc}; OP_per will start from the reference trajectory")
    return ref


def resample_reference(ref: ReferenceSolution, step: float) -> ReferenceSolution:
    """The reference restricted to OP_per's horizon [t1, T] on a uniform mesh of ``step`` seconds
    (states interpolated linearly at the nodes, excitations at the interval midpoints), so OP_per
    can be solved on another mesh from the same t1 state (mesh studies). ``(T - t1) / step`` must
    be a whole number; the OP_per(0) base is not carried over (it belongs to the old mesh)."""
    import copy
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
    s = _replace(ref.settings, mesh_step=float(step), mesh_fine_step=None)
    return ReferenceSolution(rec, mesh, ref.touchdown, t1, 0, dict(ref.rms_error), ref.data, s,
                             ref.build_seconds, None)


def _replace(s: OcpSettings, **changes) -> OcpSettings:
    """A copy of settings with some fields changed."""
    import copy
    out = copy.deepcopy(s)
    for k, v in changes.items():
        setattr(out, k, v)
    return out


#: Named entries of ``ocp.extra_starts`` (the audit's independent starts, :mod:`skiacl.ocp.audit`).
NAMED_STARTS = ("reference", "adaptive")


def extra_start_plan(s: OcpSettings, warm: bool) -> list[tuple[dict, bool, str]]:
    """The extra starts of ``s.extra_starts`` as (IPOPT options, cold, description): an entry
    that is a dict of IPOPT options is solved from the study's own start with those options
    merged over OP_per's; ``"adaptive"`` is ``{mu_strategy: adaptive}`` so; ``"reference"`` is a
    cold start (primal only, OP_per's options without the warm-start ones) from OP_ref's
    trajectory with the study's guess (``per_guess``), the audit's ``reference`` start."""
    out = []
    for j, entry in enumerate(s.extra_starts or []):
        if entry == "reference":
            out.append((s.ipopt_options(True, warm=False), True, "reference (OP_ref's trajectory, primal only)"))
        elif entry == "adaptive":
            out.append((s.ipopt_options(True, warm=warm) | {"mu_strategy": "adaptive"}, False, "adaptive barrier"))
        elif isinstance(entry, dict):
            out.append((s.ipopt_options(True, warm=warm) | dict(entry), False, f"IPOPT options {dict(entry)}"))
        else:
            raise ValueError(f"ocp.extra_starts.{j} = {entry!r}: expected IPOPT options (a mapping) or one of "
                             f"{list(NAMED_STARTS)}")
    return out


class PerturbedProblem:
    """OP_per built once for a reference; :meth:`solve` handles one perturbation.

    With ``warm_start_from: op_per_0`` (default) every landing starts from OP_per(0)'s primal
    and dual solution (``base``, or ``ref.base``, else solved here once) with IPOPT's warm-start
    options; with ``reference`` from OP_ref's trajectory, primal only (the first version).
    """

    def __init__(self, model: SkierModel, ref: ReferenceSolution, s: OcpSettings | None = None, log: Log = print,
                 base: BaseSolution | None = None):
        self.model, self.ref = model, ref
        self.s = s or ref.settings
        k1 = ref.k1
        self.mesh = ref.mesh.sub(k1)
        X_study, U_study = ref.study_states()
        self.X_ref = X_study[:, k1:]
        self.U_ref = U_study[:, k1:]
        self.base = None
        warm = self.s.warm_start_from == "op_per_0"
        if warm:
            # the reference's OP_per(0) serves only settings that define the same OP_per(0)
            self.base = base or (ref.base if same_base_problem(ref.settings, self.s) else None)
            if base is None and ref.base is not None and self.base is None:
                log("OP_per(0) of the reference was solved with other OP_per settings: solving it again")
            if self.base is None and ref.base_failure:
                log(f"warning: {ref.base_failure}; starting every landing from the reference trajectory")
                warm = False
            elif self.base is None:
                try:
                    self.base = solve_base(model, ref, self.s, log=log)
                except RuntimeError as exc:
                    log(f"warning: {exc}; starting every landing from the reference trajectory instead")
                    warm = False
        if self.base is not None:
            if self.base.X.shape != (model.nx, self.mesh.n + 1):
                raise ValueError(f"OP_per(0) solution has {self.base.X.shape[1]} nodes, OP_per's mesh "
                                 f"{self.mesh.n + 1}: it belongs to another mesh")
        log(f"OP_per: building NLP, {self.mesh.describe()}")
        self.tr = build_transcription(model, self.mesh, per_objective(model, self.s),
                                      ipopt_options=self.s.ipopt_options(True, warm=warm),
                                      derivatives=self.s.derivatives, codegen=self.s.codegen, log=log)
        log(f"OP_per: built in {self.tr.build_seconds:.1f} s ({self.tr.n_var} variables, {self.tr.n_con} constraints)")
        # multi-start: the same NLP solved again from other starts (:func:`extra_start_plan`)
        self.extra = []
        for j, (opts, cold, what) in enumerate(extra_start_plan(self.s, warm)):
            tr = build_transcription(model, self.mesh, per_objective(model, self.s), ipopt_options=opts,
                                     derivatives=self.s.derivatives, codegen=self.s.codegen, log=log)
            self.extra.append((tr, cold))
            log(f"OP_per: extra start {j + 1}: {what}")
        self.posture_idx = np.array([coordinate_of(model, n) for n in POSTURE])
        self._spent = 0
        # impact-adaptive refinement of every landing around its own IGC (skiacl.ocp.refine)
        from .refine import RefinementSettings, Refiner
        rs = RefinementSettings.from_dict(self.s.refinement)
        self.refiner = Refiner(self, rs, log) if rs.enabled else None
        # continuation from OP_per(0) (skiacl.ocp.continuation): the corrector's solver and S
        self.ctr, self.sensitivity = None, None
        if self.s.continuation.get("enabled"):
            from .continuation import prepare
            self.ctr, self.sensitivity = prepare(self, log)

    def state_bounds(self, eps_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-node state bounds encoding the boundary conditions of OP_per(eps)."""
        m, n = self.model, self.mesh.n
        lo, hi = default_bounds(m)
        xl = np.repeat(lo[:, None], n + 1, axis=1)
        xh = np.repeat(hi[:, None], n + 1, axis=1)
        x1 = self.X_ref[:, 0].copy()
        x1[self.posture_idx] += eps_rad
        fixed = [0, 1] + list(self.posture_idx)
        if self.s.fix_ski_shape_at_t1:
            fixed += list(range(9, m.nq))
        if self.s.fix_velocities_at_t1:
            fixed += list(range(m.nq, 2 * m.nq))
        if self.s.fix_muscle_states_at_t1:
            fixed += list(range(2 * m.nq, m.nx))
        elif self.s.match_muscle_states_at_t1:
            # the perturbation changes the posture at t1, not the muscles: activations as the
            # reference's (activation cannot jump), fibre lengths shifted with the muscle-tendon
            # lengths so that every tendon keeps the reference's length and force
            q_ref = self.X_ref[:m.nq, 0]
            lmt = self._lmt_one()
            shift = np.array(lmt(x1[:m.nq])).ravel() - np.array(lmt(q_ref)).ravel()
            rows = slice(2 * m.nq, 2 * m.nq + m.nmus)
            x1[rows] = np.clip(x1[rows] + shift, lo[rows], hi[rows])
            fixed += list(range(2 * m.nq, m.nx))
        fixed = np.array(sorted(set(fixed)))
        xl[fixed, 0] = xh[fixed, 0] = x1[fixed]
        xT = self.X_ref[:, -1]
        xl[self.posture_idx, -1] = xh[self.posture_idx, -1] = xT[self.posture_idx]
        return xl, xh

    def guess(self, eps_rad: np.ndarray, base_X: np.ndarray | None = None,
              base_U: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Warm start for OP_per(eps) from the reference (or ``base``), by ``settings.per_guess``:

        ``"ramp"``: the perturbation added to the posture, fading linearly to zero at T (the
        first working version; the skis of a perturbed posture dig into the snow at touchdown).
        ``"kinematic"``: the perturbation expressed in absolute segment angles; the legs' part
        fades out smoothly by touchdown (the skis land flat where the reference's did), the
        trunk's over the horizon (the hip angle keeps the thigh's absolute angle); fibre lengths
        shifted with the muscle-tendon lengths so tendon forces stay the reference's. Velocities
        are the exact time derivatives of the added offsets.
        """
        if base_X is None:
            base_X, base_U = (self.X_ref, self.U_ref) if self.base is None else (self.base.X, self.base.U)
        X, U = base_X.copy(), base_U.copy()
        m, t = self.model, self.mesh.nodes
        if self.s.per_guess == "ramp":
            ramp = 1.0 - (t - self.mesh.t0) / self.mesh.duration
            X[self.posture_idx] += np.outer(eps_rad, ramp)
            X[m.nq + self.posture_idx] += np.outer(eps_rad, -np.full(self.mesh.n + 1, 1.0 / self.mesh.duration))
            return X, U
        e = dict(zip(POSTURE, eps_rad))
        t_td = max(self.ref.touchdown, self.mesh.t0 + 2 * float(self.mesh.steps[0]))
        f_leg, df_leg = _fade(t, self.mesh.t0, t_td)
        f_tr, df_tr = _fade(t, self.mesh.t0, float(t[-1]))
        offsets = {"trunk": (e["trunk"] * f_tr, e["trunk"] * df_tr)}
        for side in ("r", "l"):
            thigh = e["trunk"] + e[f"hip_{side}"]
            shank = thigh + e[f"knee_{side}"]
            foot = shank + e[f"ankle_{side}"]
            a_thigh, a_shank, a_foot = (v * f_leg for v in (thigh, shank, foot))
            d_thigh, d_shank, d_foot = (v * df_leg for v in (thigh, shank, foot))
            offsets[f"hip_{side}"] = (a_thigh - offsets["trunk"][0], d_thigh - offsets["trunk"][1])
            offsets[f"knee_{side}"] = (a_shank - a_thigh, d_shank - d_thigh)
            offsets[f"ankle_{side}"] = (a_foot - a_shank, d_foot - d_shank)
        q_before = X[:m.nq].copy()
        for name, (dq, dqd) in offsets.items():
            i = coordinate_of(m, name)
            X[i] += dq
            X[m.nq + i] += dqd
        lmt = self._lmt_function()
        shift = np.array(lmt(X[:m.nq])) - np.array(lmt(q_before))
        lo, hi = default_bounds(m)
        rows = slice(2 * m.nq, 2 * m.nq + m.nmus)
        X[rows] = np.clip(X[rows] + shift, lo[rows, None], hi[rows, None])
        return X, U

    def _lmt_one(self):
        """Muscle-tendon lengths (m) of all muscles as a function of one posture q."""
        if getattr(self, "_lmt1", None) is None:
            q = ca.SX.sym("q", self.model.nq)
            self._lmt1 = ca.Function("lmt1", [q], [ca.vertcat(*self.model.muscle_tendon_lengths(q))])
        return self._lmt1

    def _lmt_function(self):
        """Muscle-tendon lengths (m) of all muscles as a function of q, mapped over the nodes."""
        if getattr(self, "_lmt", None) is None:
            self._lmt = self._lmt_one().map(self.mesh.n + 1)
        return self._lmt

    def _attempt(self, eps_rad: np.ndarray, X0: np.ndarray, U0: np.ndarray, attempts: list,
                 label: str, lam: tuple | None = None, tr: Transcription | None = None,
                 cold: bool = False) -> tuple[SolveRecord, tuple | None]:
        """One IPOPT solve of OP_per(eps) from (X0, U0), warm-started with ``lam`` or OP_per(0)'s
        multipliers (primal only when ``cold``); its status is appended to ``attempts``."""
        tr = tr or self.tr
        xl, xh = self.state_bounds(eps_rad)
        lbx, ubx = tr.bounds(xl, xh)
        z0 = np.clip(tr.pack(X0, U0), lbx, ubx)
        if lam is None and self.base is not None and not cold:
            lam = (self.base.lam_x, self.base.lam_g)
        sol = tr.solve(z0, lbx, ubx, lam_x0=None if lam is None else lam[0],
                       lam_g0=None if lam is None else lam[1])
        self._spent += max(0, int(sol["stats"].get("iter_count", 0)))  # every attempt's iterations count
        attempts.append(f"{label}:{sol['stats'].get('return_status')}")
        return (_record(tr, sol, lbx, ubx, self.s.touchdown_threshold, attempts),
                (sol["lam_x"], sol["lam_g"]))

    def _best_of_starts(self, eps: np.ndarray, rec: SolveRecord, attempts: list) -> SolveRecord:
        """With ``extra_starts``: solve again from each extra start (:func:`extra_start_plan`) and
        keep the successful solve with the lowest objective (J2); ties keep the first. Every
        start's status and objective is listed in ``attempts``; the winner is named last."""
        if not self.extra:
            return rec
        best, name = rec, "warm_start"
        attempts[-1] += f":J2={rec.objective:.6g}" if rec.ok else ""
        for j, (tr, cold) in enumerate(self.extra, start=1):
            X0, U0 = self.guess(eps, self.X_ref, self.U_ref) if cold else self.guess(eps)
            r, _ = self._attempt(eps, X0, U0, attempts, f"start_{j}", tr=tr, cold=cold)
            if r.ok:
                attempts[-1] += f":J2={r.objective:.6g}"
            if r.ok and (not best.ok or r.objective < best.objective):
                best, name = r, f"start_{j}"
        attempts.append(f"best:{name}")
        best.attempts = attempts
        return best

    def solve(self, eps_deg, index: int = -1, log: Log | None = None) -> LandingResult:
        """Solve OP_per(eps) (eps in degrees, POSTURE order). Never raises on solver failure: a
        failed landing is returned with its status. Fallback when IPOPT fails from the warm start:
        a homotopy in eps (solve eps/K, 2 eps/K, ..., eps, each warm-started from the previous
        solution with the remaining perturbation added as a fading ramp)."""
        eps_deg = np.asarray(eps_deg, dtype=float)
        eps = np.radians(eps_deg)
        t0, c0 = time.perf_counter(), time.process_time()
        attempts: list = []
        lam0, refinement = None, None
        self._spent = 0  # IPOPT iterations of this landing's solves on the study mesh (all attempts)
        try:
            rec, cont_iterations = None, 0
            if self.ctr is not None:  # the branch connected to OP_per(0); today's path if it is lost
                from .continuation import solve_continuation
                cont = solve_continuation(self, eps, attempts)
                rec, cont_iterations = cont.record, cont.iterations
                if rec is not None:
                    rec.iterations = cont_iterations
                else:
                    attempts.append("fallback")
            if rec is None:
                rec, lam0 = self._attempt(eps, *self.guess(eps), attempts, "warm_start")
                steps = int(self.s.homotopy_steps)
                if not rec.ok and steps > 1:
                    X, U = (self.X_ref, self.U_ref) if self.base is None else (self.base.X, self.base.U)
                    done, lam = np.zeros_like(eps), None
                    for j in range(1, steps + 1):
                        target = eps * j / steps
                        rec_j, lam = self._attempt(target, *self.guess(target - done, X, U), attempts,
                                                   f"homotopy_{j}/{steps}", lam)
                        if not rec_j.ok:
                            rec = rec_j
                            break
                        X, U, done = rec_j.X, rec_j.U, target
                        rec, lam0 = rec_j, lam
            chosen = rec
            rec = self._best_of_starts(eps, rec, attempts)
            # every IPOPT iteration of the landing: failed attempts (a warm start that ended
            # infeasible before the homotopy, the extra starts) and the continuation's correctors
            rec.iterations = int(self._spent + cont_iterations)
            rec.wall_seconds = time.perf_counter() - t0
            if self.refiner is not None:  # impact-adaptive refinement (skiacl.ocp.refine)
                refinement = self.refiner.refine(eps, rec, lam0 if rec is chosen else None,
                                                 time.process_time() - c0, attempts)
                rec.attempts = attempts
                rec.wall_seconds = time.perf_counter() - t0
        except Exception as exc:  # a crash inside the solver is a failed landing, not a dead batch
            nan = np.full((self.model.nx, self.mesh.n + 1), np.nan)
            rec = SolveRecord("failed", f"exception: {type(exc).__name__}: {exc}", -1, np.nan, np.nan, np.nan,
                              time.perf_counter() - t0, {}, self.mesh.nodes, nan,
                              np.full((self.model.nu, self.mesh.n), np.nan),
                              Analysis(np.full((2, self.mesh.n), np.nan), np.full((2, self.mesh.n + 1), np.nan),
                                       np.nan, {k: np.nan for k in POSTURE}, np.full(2, np.nan), np.full(2, np.nan)),
                              attempts)
        if log:
            log(f"landing {index}: {rec.status} ({rec.return_status}), {rec.iterations} it, "
                f"{rec.wall_seconds:.1f} s, peak ACL R {rec.analysis.peak_acl[0]:.0f} N L {rec.analysis.peak_acl[1]:.0f} N")
        return LandingResult(index, eps_deg, rec, refinement)
