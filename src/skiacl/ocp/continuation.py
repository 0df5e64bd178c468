"""OP_per as a parametric NLP in eps: the solution's sensitivity and predictor-corrector continuation.

OP_per(eps) fixes the posture at t1 through the bounds, lbx = ubx = posture_ref(t1) + eps, so eps
is a parameter of the NLP's bounds. At a primal-dual solution (z, lam_g, lam_x) of

    min f(z)  s.t.  g(z) = 0,  lbx <= z <= ubx        (CasADi's Lagrangian f + lam_g'g + lam_x'z)

with active set A (fixed variables and strongly active bounds) and free set F, the derivative of
the solution with respect to the active bounds b_A (sIPOPT-style parametric sensitivity) solves one
KKT system with one right-hand side per direction:

    [ H_FF  J_F' ] [ dz_F   ]     [ H_FA db_A ]
    [ J_F   0    ] [ dlam_g ] = - [ J_A  db_A ],    dz_A = db_A,
    dlam_x_A = -(H_AF dz_F + H_AA db_A + J_A' dlam_g),  dlam_x_F = 0,

with H the Hessian of the Lagrangian and J the constraint Jacobian (both from the built solver, so
the compiled and the SX derivatives give the same S). Seven directions cover the seven posture
angles: ``S = dz*/deps`` (scaled decision variables per radian).

Continuation (:func:`solve_continuation`) follows the path s*eps, s from 0 to 1, from OP_per(0):
each step is predicted with the tangent at the current solution (primal and dual, clipped to the
bounds) and corrected by IPOPT warm-started from it (OP_per's warm-start options); a failed
corrector halves the step; the number of corrector solves is bounded. The study's solution of a landing is the local
optimum on the branch continuously connected to OP_per(0) (docs/method/ocp.md, docs/glossary.md).

``problem`` arguments are :class:`skiacl.ocp.perturbed.PerturbedProblem` objects (that module
builds on this one, so it is not imported here).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .collocation import Transcription, build_transcription
from .objectives import per_objective
from .records import BaseSolution, make_record

__all__ = ["Sensitivity", "ContinuationStep", "ContinuationResult", "kkt_sensitivity", "posture_seed",
           "base_sensitivity", "predict", "warm_start_distance", "solve_continuation"]

Log = Callable[[str], None]


@dataclass
class Sensitivity:
    """Derivative of a primal-dual solution with respect to eps (per radian, POSTURE order).

    ``dz`` (n_var, 7): scaled decision variables (z = x / state_scale, excitations unscaled);
    ``dlam_x`` (n_var, 7) and ``dlam_g`` (n_con, 7): IPOPT's bound and constraint multipliers.
    ``n_active``: bounds treated as active (fixed variables included); ``seconds``: wall time of
    the assembly and the one sparse LU factorisation."""

    dz: np.ndarray
    dlam_x: np.ndarray
    dlam_g: np.ndarray
    n_active: int = 0
    seconds: float = 0.0


def barrier_diagonal(z: np.ndarray, lam_x: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                     floor: float = 1e-14) -> np.ndarray:
    """IPOPT's primal-dual barrier term Sigma_i = |lam_x_i| / gap_i of every variable that is not
    fixed: the bound multiplier over the distance to the bound it belongs to (CasADi: lam_x < 0 on
    the lower, > 0 on the upper bound). Linearising the complementarity z_b * gap = mu gives
    d lam_x = Sigma dz, so a strongly active bound (gap -> 0) keeps its variable, an inactive one
    (lam_x -> 0) leaves it free, with no threshold in between (sIPOPT's choice)."""
    gap = np.where(lam_x < 0, z - lbx, ubx - z)
    return np.abs(lam_x) / np.maximum(gap, floor)


def kkt_sensitivity(tr: Transcription, z: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray,
                    lbx: np.ndarray, ubx: np.ndarray, dbound: np.ndarray, p: np.ndarray | None = None) -> Sensitivity:
    """Sensitivity of the solution (z, lam_x, lam_g) of ``tr``'s NLP when the fixed variables'
    values (lbx = ubx) move by ``dbound`` (n_var, k) per unit parameter. The other bounds enter
    through IPOPT's barrier diagonal (:func:`barrier_diagonal`). One sparse LU factorisation of
    the reduced KKT matrix, k right-hand sides."""
    import casadi as ca
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    t0 = time.perf_counter()
    z, lam_x, lam_g = (np.asarray(v, float).ravel() for v in (z, lam_x, lam_g))
    lbx, ubx = np.asarray(lbx, float).ravel(), np.asarray(ubx, float).ravel()
    dbound = np.asarray(dbound, float).reshape(tr.n_var, -1)
    k = dbound.shape[1]
    pv = ca.DM() if p is None else ca.DM(p)
    solver = tr.solver
    hu = sp.csc_matrix(solver.get_function("nlp_hess_l")(z, pv, 1.0, lam_g).sparse())  # upper triangle
    H = (hu + sp.triu(hu, 1).T).tocsc()
    J = sp.csc_matrix(solver.get_function("nlp_jac_g")(z, pv)[1].sparse())
    fixed = lbx == ubx
    F, A = np.flatnonzero(~fixed), np.flatnonzero(fixed)
    sigma = barrier_diagonal(z[F], lam_x[F], lbx[F], ubx[F])
    dzA = dbound[A]
    HFF = H[F][:, F] + sp.diags(sigma)
    HFA = H[F][:, A]
    JF, JA = J[:, F], J[:, A]
    K = sp.bmat([[HFF, JF.T], [JF, None]], format="csc")
    rhs = -np.vstack([HFA @ dzA, JA @ dzA])
    sol = splu(K).solve(rhs)
    if not np.all(np.isfinite(sol)):
        raise np.linalg.LinAlgError("reduced KKT matrix of OP_per is singular at the solution")
    dz = np.zeros((tr.n_var, k))
    dz[F] = sol[:F.size]
    dz[A] = dzA
    dlam_g = sol[F.size:]
    dlam_x = np.zeros((tr.n_var, k))
    dlam_x[F] = sigma[:, None] * dz[F]
    dlam_x[A] = -(H[A][:, F] @ dz[F] + H[A][:, A] @ dzA + JA.T @ dlam_g)
    return Sensitivity(dz, dlam_x, dlam_g, int(A.size), time.perf_counter() - t0)


def posture_seed(problem, h: float = 1e-3) -> np.ndarray:
    """d lbx / d eps = d ubx / d eps (n_var, 7) in scaled variables, per radian: how eps moves
    the fixed values of OP_per's boundary conditions. eps moves the posture at t1 and, with
    ``match_muscle_states_at_t1``, the fibre lengths at t1 with the muscle-tendon lengths (linear
    in q: the model's moment arms are constant), so central differences of
    :meth:`~skiacl.ocp.perturbed.PerturbedProblem.state_bounds` with step ``h`` rad are exact up to rounding (about
    1e-13 relative). Entries whose bounds do not move (infinite or constant) are 0."""
    tr = problem.tr
    k = len(problem.posture_idx)
    seed = np.zeros((tr.n_var, k))
    for j in range(k):
        e = np.zeros(k)
        e[j] = h
        lp, _ = tr.bounds(*problem.state_bounds(e))
        lm, _ = tr.bounds(*problem.state_bounds(-e))
        with np.errstate(invalid="ignore"):
            d = (lp - lm) / (2.0 * h)
        seed[:, j] = np.where(np.isfinite(d), d, 0.0)
    return seed


def _base_point(problem, base: BaseSolution, tr: Transcription | None = None):
    """Packed z, multipliers and bounds of OP_per(0) in ``tr`` (default the problem's)."""
    tr = tr or problem.tr
    xl, xh = problem.state_bounds(np.zeros(len(problem.posture_idx)))
    lbx, ubx = tr.bounds(xl, xh)
    z = np.clip(tr.pack(base.X, base.U), lbx, ubx)
    return z, np.asarray(base.lam_x, float), np.asarray(base.lam_g, float), lbx, ubx


def base_sensitivity(problem, base: BaseSolution,
                     tr: Transcription | None = None) -> Sensitivity:
    """S = dz*/deps at OP_per(0) (``base``), primal and dual, 7 directions (per radian)."""
    z, lx, lg, lbx, ubx = _base_point(problem, base, tr)
    return kkt_sensitivity(tr or problem.tr, z, lx, lg, lbx, ubx, posture_seed(problem))


def predict(z: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray, sens: Sensitivity, deps: np.ndarray,
            lbx: np.ndarray, ubx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent predictor z + S deps (deps in rad), primal and dual; the primal clipped to the
    bounds of the target problem (``lbx``, ``ubx``), bound multipliers kept on their sign where
    the primal was clipped off the bound they belong to."""
    deps = np.asarray(deps, float)
    zp = np.clip(z + sens.dz @ deps, lbx, ubx)
    lxp = lam_x + sens.dlam_x @ deps
    lgp = lam_g + sens.dlam_g @ deps
    # a multiplier whose sign flipped would name the other bound: set it to zero instead
    flipped = np.sign(lxp) * np.sign(lam_x) < 0
    lxp = np.where(flipped, 0.0, lxp)
    return zp, lxp, lgp


def warm_start_distance(z_start: np.ndarray, z_solution: np.ndarray) -> float:
    """Distance of a start from the converged solution: Euclidean norm over the scaled decision
    variables (states / state_scale, excitations), dimensionless. (Not the max norm: OP_per's
    optimum is flat in a few directions, where IPOPT stops anywhere within about 0.1.)"""
    return float(np.linalg.norm(np.asarray(z_start) - np.asarray(z_solution)))


@dataclass
class ContinuationStep:
    """One corrector solve: path parameter reached (or tried) ``s``, IPOPT's status and iterations,
    wall time (s), and the distance (:func:`warm_start_distance`) of the predicted start from the corrected solution."""

    s: float
    return_status: str
    ok: bool
    iterations: int
    seconds: float
    prediction_distance: float

    def label(self, k: int) -> str:
        """The step as an entry of the landing's ``attempts``: ``cont_<k>:s=<s>:<status>:it=<n>``."""
        return f"cont_{k}:s={self.s:.6g}:{self.return_status}:it={self.iterations}"


@dataclass
class ContinuationResult:
    """Outcome of :func:`solve_continuation`: the final record (None if the branch was lost), the
    steps, and whether s reached 1."""

    record: object
    steps: list = field(default_factory=list)
    reached: bool = False

    @property
    def iterations(self) -> int:
        """IPOPT iterations summed over every corrector step."""
        return int(sum(max(st.iterations, 0) for st in self.steps))


def solve_continuation(problem, eps_rad: np.ndarray, attempts: list,
                       log: Log | None = None) -> ContinuationResult:
    """Follow OP_per(s eps), s: 0 -> 1, from OP_per(0) (``problem.base`` with its sensitivity).

    Steps of ``continuation.initial_step`` (default 1: a single predicted step), halved after a
    failed corrector, never below ``min_step``; at most ``max_steps`` corrector solves. After an
    accepted intermediate step the tangent is recomputed at the new solution. Each step is appended
    to ``attempts``. Returns the last accepted solve's record when s reached 1."""
    c = problem.s.continuation
    tr = problem.ctr
    eps_rad = np.asarray(eps_rad, float)
    base = problem.base
    z, lx, lg, _, _ = _base_point(problem, base, tr)
    sens = problem.sensitivity
    s, step = 0.0, float(c["initial_step"])
    out = ContinuationResult(None)
    while s < 1.0 and len(out.steps) < int(c["max_steps"]):
        s_new = min(1.0, s + step)
        xl, xh = problem.state_bounds(eps_rad * s_new)
        lbx, ubx = tr.bounds(xl, xh)
        zp, lxp, lgp = predict(z, lx, lg, sens, eps_rad * (s_new - s), lbx, ubx)
        sol = tr.solve(zp, lbx, ubx, lam_x0=lxp, lam_g0=lgp)
        rec = make_record(tr, sol, lbx, ubx, problem.s.touchdown_threshold, attempts)
        st = ContinuationStep(s_new, str(sol["stats"].get("return_status", "")), rec.ok,
                              int(sol["stats"].get("iter_count", -1)), float(sol["wall"]),
                              warm_start_distance(zp, sol["z"]))
        out.steps.append(st)
        attempts.append(st.label(len(out.steps)))
        if log:
            log(f"continuation step {len(out.steps)}: s = {s_new:.4g}, {st.return_status}, {st.iterations} it")
        if rec.ok:
            s, z, lx, lg = s_new, sol["z"], sol["lam_x"], sol["lam_g"]
            out.record = rec
            if s < 1.0:
                sens = kkt_sensitivity(tr, z, lx, lg, lbx, ubx, posture_seed(problem))
                step = min(step * 2.0, 1.0 - s) if c["grow"] else step
        else:
            step *= 0.5
            if step < float(c["min_step"]) - 1e-15:
                break
    out.reached = s >= 1.0
    if not out.reached:
        out.record = None
    return out


def sensitivity_or_none(problem, base: BaseSolution, log: Log | None = None) -> Sensitivity | None:
    """:func:`base_sensitivity`, or None (with a warning) when the reduced KKT matrix is singular:
    the continuation then computes nothing and every landing takes the warm-start path."""
    try:
        sens = base_sensitivity(problem, base)
    except (np.linalg.LinAlgError, RuntimeError) as exc:
        if log:
            log(f"warning: no sensitivity of OP_per(0): {exc}")
        return None
    if log:
        log(f"OP_per(0): sensitivity dz/deps in {sens.seconds:.2f} s ({sens.n_active} fixed variables)")
    return sens


def _fits(sens: Sensitivity | None, tr: Transcription) -> bool:
    return sens is not None and sens.dz.shape[0] == tr.n_var and sens.dlam_g.shape[0] == tr.n_con


def prepare(problem, log: Log | None = None) -> tuple[Transcription | None, Sensitivity | None]:
    """The corrector's solver (OP_per with ``OcpSettings.corrector_options``) and the sensitivity
    at OP_per(0) (the stored one when it fits the mesh, else computed here). (None, None) without
    an OP_per(0) solution to start from: the study then solves every landing by the warm start."""
    if problem.base is None:
        if log:
            log("warning: ocp.continuation needs OP_per(0) (warm_start_from: op_per_0); solving without it")
        return None, None
    sens = problem.base.sensitivity if _fits(problem.base.sensitivity, problem.tr) else None
    if sens is None:
        sens = sensitivity_or_none(problem, problem.base, log)
        if sens is None:
            return None, None
    s = problem.s
    ctr = build_transcription(problem.model, problem.mesh, per_objective(problem.model, s),
                              ipopt_options=s.corrector_options(), derivatives=s.derivatives,
                              codegen=s.codegen, log=log or (lambda _m: None))
    if log:
        log(f"OP_per: continuation corrector built in {ctr.build_seconds:.1f} s")
    return ctr, sens
