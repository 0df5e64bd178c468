"""OP_per(eps): the perturbed, predictive landing.

On [t1, T] (t1 = touchdown - 0.1 s of the reference) minimise J2
(:func:`skiacl.ocp.objectives.per_objective`) subject to the dynamics, 0 <= u <= 1,
posture(t1) = posture_ref(t1) + eps and posture(T) = posture_ref(T), the hip position at t1 as in
the reference and (configurable) the velocities, the ski shape and the muscle states at t1 as in
the reference. Posture = trunk angle and both legs' hip, knee, ankle angles. OP_per(0), the
unperturbed landing (:func:`solve_base`), is the warm start of the audit's and certification's
kinematic and adaptive starts, and of every landing with ``warm_start_from: op_per_0``.
"""
from __future__ import annotations

import sys
import time
from typing import Callable

import casadi as ca
import numpy as np

from ..model import SkierModel
from .analysis import Analysis, coordinate_of
from .collocation import Transcription, build_transcription, default_bounds
from .continuation import prepare, sensitivity_or_none, solve_continuation
from .objectives import per_objective
from .records import BaseSolution, LandingResult, SolveRecord, make_record, replace_settings
from .refine import RefinementSettings, Refiner
from .settings import POSTURE, OcpSettings, same_base_problem
from .tracking import ReferenceSolution

__all__ = ["PerturbedProblem", "solve_base", "extra_start_plan", "NAMED_STARTS", "fade"]

Log = Callable[[str], None]


def fade(t: np.ndarray, t_a: float, t_b: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth fade 1 -> 0 on [t_a, t_b] (1 - smoothstep, zero slope at both ends) and its time
    derivative (1/s); 1 before t_a, 0 after t_b."""
    s = np.clip((t - t_a) / (t_b - t_a), 0.0, 1.0)
    inside = (t > t_a) & (t < t_b)
    return 1.0 - s * s * (3.0 - 2.0 * s), np.where(inside, -6.0 * s * (1.0 - s) / (t_b - t_a), 0.0)


def solve_base(model: SkierModel, ref: ReferenceSolution, s: OcpSettings | None = None,
               log: Log = print, workers: int = 1) -> BaseSolution:
    """Solve OP_per(0) from the reference (cold start, OP_per's IPOPT options), and once more with
    each entry of ``ocp.base_starts`` (IPOPT options merged over OP_per's); the converged solve
    with the lowest J2 is the base (OP_per(0) has several local optima, and every landing's warm
    start is this one). Its ``starts`` lists every solve (options, status, J2, iterations,
    seconds). With ``workers`` > 1 (on Linux) the starts are solved in that many forked processes
    at once, each the same IPOPT solve from the same point as in this process (:func:`_base_sols`).
    Raises if none converges: without it the study has no consistent warm start."""
    s = s or ref.settings
    cold = PerturbedProblem(model, ref, replace_settings(s, warm_start_from="reference",
                                                         continuation=dict(s.continuation, enabled=False)),
                            log=log)
    X0, U0 = cold.guess(np.zeros(len(POSTURE)))
    xl, xh = cold.state_bounds(np.zeros(len(POSTURE)))
    lbx, ubx = cold.tr.bounds(xl, xh)
    z0 = np.clip(cold.tr.pack(X0, U0), lbx, ubx)
    overs = [{}] + [dict(o) for o in (s.base_starts or [])]
    best, tried = None, []
    for j, (over, sol) in enumerate(zip(overs, _base_sols(cold, s, overs, z0, lbx, ubx, workers, log))):
        rec = make_record(cold.tr, sol, lbx, ubx, cold.s.touchdown_threshold, [sol["stats"].get("return_status")])
        wall = float(sol["wall"])
        what = "OP_per's options" if not over else f"options {over}"
        log(f"OP_per(0) start {j} ({what}): {rec.status} ({rec.return_status}) in {rec.iterations} iterations, "
            f"{wall:.1f} s, objective {rec.objective:.6g}")
        tried.append({"options": over, "status": rec.status, "j2": float(rec.objective),
                      "iterations": int(rec.iterations), "wall_seconds": wall})
        if rec.ok and (best is None or rec.objective < best[1].objective):
            best = (j, rec, sol, wall)
    if best is None:
        raise RuntimeError(f"OP_per(0) (the unperturbed landing with OP_per's objective) did not converge from "
                           f"any of its {len(tried)} start(s): {[t['status'] for t in tried]}; "
                           f"use ocp.warm_start_from: reference")
    j, rec, sol, wall = best
    if len(tried) > 1:
        log(f"OP_per(0): start {j} has the lowest J2 ({rec.objective:.6g}) of {len(tried)}")
    base = BaseSolution(rec.X, rec.U, sol["lam_x"], sol["lam_g"], rec.status, rec.return_status,
                        rec.iterations, rec.objective, wall, starts=tried)
    base.sensitivity = sensitivity_or_none(cold, base, log)
    return base


_BASE_JOB: dict = {}  # what the forked workers of _base_sols read (set before the fork)


def _base_solve(j: int) -> dict:
    """Start ``j`` of :data:`_BASE_JOB`: the IPOPT solve of OP_per(0) with its options (a worker)."""
    job = _BASE_JOB
    over = job["overs"][j]
    cold, s = job["cold"], job["s"]
    tr = cold.tr if not over else cold.transcription({**s.ipopt_options(True), **over}, log=lambda _m: None)
    return tr.solve(job["z0"], job["lbx"], job["ubx"])


def _base_sols(cold: "PerturbedProblem", s: OcpSettings, overs: list, z0, lbx, ubx, workers: int,
               log: Log) -> list[dict]:
    """The IPOPT solutions (:meth:`Transcription.solve`) of OP_per(0) from each entry of ``overs``
    (IPOPT options over OP_per's; {} = OP_per's own), in order: one after another, or with
    ``workers`` > 1 on Linux in that many forked processes (each builds its start's NLP and solves
    it; CasADi and IPOPT are single-threaded here, the thread limits are inherited). A pool that
    cannot run falls back to solving here."""
    _BASE_JOB.update(cold=cold, s=s, overs=overs, z0=z0, lbx=lbx, ubx=ubx)
    try:
        n = min(int(workers), len(overs))
        if n > 1 and sys.platform.startswith("linux"):
            import multiprocessing as mp
            t0 = time.perf_counter()
            try:
                with mp.get_context("fork").Pool(n) as pool:
                    out = pool.map(_base_solve, range(len(overs)), chunksize=1)
                log(f"OP_per(0): {len(overs)} starts in {n} processes, {time.perf_counter() - t0:.1f} s")
                return out
            except Exception as exc:  # e.g. no fork allowed: the same solves, serially
                log(f"OP_per(0): the {n} processes failed ({type(exc).__name__}: {exc}); solving the starts here")
        return [_base_solve(j) for j in range(len(overs))]
    finally:
        _BASE_JOB.clear()


#: Named entries of ``ocp.extra_starts`` (the audit's independent starts, :mod:`skiacl.ocp.multistart`).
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

    With ``warm_start_from: reference`` (default since 0.12.0) every landing starts from OP_ref's
    trajectory with the guess's offsets, primal only, IPOPT's cold start; with ``op_per_0`` from
    OP_per(0)'s primal and dual solution (``base``, or ``ref.base``, else solved here once) with
    IPOPT's warm-start options.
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
        self.tr = self.transcription(self.s.ipopt_options(True, warm=warm), log)
        log(f"OP_per: built in {self.tr.build_seconds:.1f} s ({self.tr.n_var} variables, {self.tr.n_con} constraints)")
        # multi-start: the same NLP solved again from other starts (:func:`extra_start_plan`)
        self.extra = []
        for j, (opts, cold, what) in enumerate(extra_start_plan(self.s, warm)):
            self.extra.append((self.transcription(opts, log), cold))
            log(f"OP_per: extra start {j + 1}: {what}")
        self.posture_idx = np.array([coordinate_of(model, n) for n in POSTURE])
        self._spent = 0
        # impact-adaptive refinement of every landing around its own IGC (skiacl.ocp.refine)
        rs = RefinementSettings.from_dict(self.s.refinement)
        self.refiner = Refiner(self, rs, log) if rs.enabled else None
        # continuation from OP_per(0) (skiacl.ocp.continuation): the corrector's solver and S
        self.ctr, self.sensitivity = None, None
        if self.s.continuation.get("enabled"):
            self.ctr, self.sensitivity = prepare(self, log)

    def transcription(self, options: dict, log: Log = print) -> Transcription:
        """OP_per's transcription on the study mesh with the IPOPT ``options``."""
        return build_transcription(self.model, self.mesh, per_objective(self.model, self.s), ipopt_options=options,
                                   derivatives=self.s.derivatives, codegen=self.s.codegen, log=log)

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

        ``"ramp"``: the perturbation added to the posture, fading linearly to zero at T (the skis
        of a perturbed posture dig into the snow at touchdown).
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
        f_leg, df_leg = fade(t, self.mesh.t0, t_td)
        f_tr, df_tr = fade(t, self.mesh.t0, float(t[-1]))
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
        return (make_record(tr, sol, lbx, ubx, self.s.touchdown_threshold, attempts),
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

    def solve(self, eps_deg, index: int = -1, log: Log | None = None, settle=None) -> LandingResult:
        """Solve OP_per(eps) (eps in degrees, POSTURE order). Never raises on solver failure: a
        failed landing is returned with its status. Fallback when IPOPT fails from the warm start:
        a homotopy in eps (solve eps/K, 2 eps/K, ..., eps, each warm-started from the previous
        solution with the remaining perturbation added as a fading ramp). ``settle``: the
        refinement's stop rule (:data:`skiacl.ocp.refine.Settle`; default the study's,
        :meth:`~skiacl.ocp.refine.RefinementSettings.settle_rule`; ``False``: refine to the end)."""
        eps_deg = np.asarray(eps_deg, dtype=float)
        eps = np.radians(eps_deg)
        t0, c0 = time.perf_counter(), time.process_time()
        attempts: list = []
        lam0, refinement = None, None
        self._spent = 0  # IPOPT iterations of this landing's solves on the study mesh (all attempts)
        try:
            rec, cont_iterations = None, 0
            if self.ctr is not None:  # the branch connected to OP_per(0); the warm start if it is lost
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
                                                 time.process_time() - c0, attempts, settle=settle)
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
