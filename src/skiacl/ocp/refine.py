"""Impact-adaptive mesh refinement of one OP_per landing, and its numerical error bar.

The peak ACL force that classifies a landing is a transient 10-30 ms after initial ground contact
(IGC); a uniform study mesh (20 ms) resolves it with one or two nodes. Each landing is therefore
solved first on the study mesh (level 0), then again on meshes refined around *its own* IGC:

- level l >= 1 keeps the study mesh outside a window [IGC0 - before, IGC0 + after] (IGC0 from
  level 0, the window widened outward to the study mesh's nodes) and divides every study
  interval inside it into equal steps of ``fine_steps[l - 1]``; the study interval on either side
  is graded towards the window in halves (h/2, h/4, ..., fine, fine), so neighbouring steps
  differ by at most a factor 2 (``impact_mesh``);
- level l starts from level l-1's solution interpolated onto the new mesh, primal and dual
  (``transfer``), with OP_per's warm-start IPOPT options;
- refinement stops at the first level whose knee peaks (each change relative to the larger
  knee's peak, :func:`peaks_change`) and J2 both changed by at most ``tolerance`` from the level
  before, or after the last of ``fine_steps``.

The landing's numerical error estimate is the last change of each knee's peak between levels
(``|P_L - P_{L-1}|``: the conservative error bar when the order of convergence is unknown, as
Richardson extrapolation gives it, e.g. Roache 1998; docs/method/refinement.md, "The error bar of a peak"); a landing whose threshold test could flip within that error is
``numerically_uncertain`` (:func:`numerically_uncertain`).

Everything depends only on the landing's own solves, so results do not depend on how the study
is sharded. Units: seconds, newtons.
"""
from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .collocation import Mesh, Transcription, build_transcription
from .envelope import Envelopes, envelope_errors, settled
from .objectives import per_objective
from .records import make_record
from .tracking import solve_reference

Log = Callable[[str], None]


@dataclass(frozen=True)
class RefinementSettings:
    """``ocp.refinement`` of the study config (units: s, N; ``tolerance`` relative)."""

    enabled: bool = False
    fine_steps: tuple = (0.005, 0.0025)
    window: tuple = (0.04, 0.08)
    tolerance: float = 0.05
    peak_floor: float = 100.0
    warm_duals: bool = True
    level_ipopt: dict = field(default_factory=dict)  # IPOPT options of the refined levels, over OP_per's
    cache_size: int = 8
    reference_window: str = "horizon"
    reference_t1_from_first_level: bool = False
    reference_warm_start: bool = False
    # mesh-error envelopes per level (skiacl.ocp.envelope): {"enabled", "levels": [{"up", "down", "j2_ratio"}]}
    envelope: dict | None = None
    # the class decision the envelopes settle against, set by the study (skiacl.variants.shard_config):
    # {"threshold_n": T, "band": [lo, hi] or None}; None: every landing refined to the end
    decision: dict | None = None

    @classmethod
    def from_dict(cls, d: dict | None) -> "RefinementSettings":
        """Settings from the (validated) ``ocp.refinement`` mapping; missing keys keep defaults."""
        d = dict(d or {})
        out = cls(**{k: (tuple(v) if isinstance(v, list) and k != "envelope" else v) for k, v in d.items()})
        steps = [float(v) for v in out.fine_steps]
        if any(b >= a for a, b in zip(steps, steps[1:])):
            raise ValueError(f"ocp.refinement.fine_steps = {list(out.fine_steps)}: expected strictly decreasing steps")
        return out

    def envelopes(self) -> Envelopes | None:
        """The per-level envelopes when ``envelope.enabled``, else None."""
        e = self.envelope or {}
        return Envelopes.from_config(e.get("levels") or []) if e.get("enabled") else None

    def settle_rule(self) -> "Settle | None":
        """The study's stop rule (:func:`band_settle`) when the envelopes are enabled and the study
        set its decision (threshold and certification band), else None (refine to the end)."""
        env, dec = self.envelopes(), self.decision
        if env is None or not dec:
            return None
        band = dec.get("band")
        return band_settle(env, float(dec["threshold_n"]), None if band is None else tuple(band))


# ----------------------------------------------------------------------------- meshes
def _halvings(h: float, fine: float) -> int:
    """m with h / 2**m == fine (ValueError if ``fine`` is not ``h`` halved a whole number of times)."""
    m = math.log2(h / fine)
    if m < 1 - 1e-9 or abs(m - round(m)) > 1e-6:
        raise ValueError(f"refinement step {fine * 1e3:g} ms is not the mesh step {h * 1e3:g} ms halved "
                         f"a whole number (>= 1) of times")
    return int(round(m))


def window_nodes(coarse: Mesh, t_a: float, t_b: float) -> tuple[int, int]:
    """Node indices (ka, kb) of ``coarse`` with nodes[ka] <= t_a and nodes[kb] >= t_b, the window
    [t_a, t_b] widened outward to the mesh nodes and clipped to the horizon."""
    t = coarse.nodes
    ka = int(np.searchsorted(t, t_a + 1e-12, side="right") - 1)
    kb = int(np.searchsorted(t, t_b - 1e-12, side="left"))
    ka, kb = max(0, min(ka, coarse.n - 1)), min(coarse.n, max(kb, 1))
    return ka, max(kb, ka + 1)


def _divisions(h: float, fine: float) -> int:
    """m >= 1, the fewest halvings of ``h`` that give a step of at most ``fine`` (exact for a
    step that ``fine`` halves; the first OP_per interval, cut at t1, may be any length)."""
    return max(1, int(math.ceil(math.log2(h / fine) - 1e-9)))


def impact_mesh(coarse: Mesh, ka: int, kb: int, fine: float) -> Mesh:
    """``coarse`` with its intervals ka..kb-1 divided into equal steps of ``fine`` seconds (at
    most ``fine`` for an interval that ``fine`` does not halve) and the interval on either side
    graded towards them (h/2, h/4, ..., h/2^m, h/2^m); intervals already at most ``fine`` long are
    kept. Every node of ``coarse`` is a node of the result; neighbouring steps differ by at most
    a factor 2 when ``coarse`` is uniform."""
    out = []
    for k, h in enumerate(coarse.steps):
        h = float(h)
        if h <= fine * (1 + 1e-9):  # already fine (a graded study mesh, a short interval at t1): kept
            out.append(h)
        elif ka <= k < kb:
            m = _divisions(h, fine)
            out += [h / 2 ** m] * 2 ** m
        elif k in (ka - 1, kb):
            m = _divisions(h, fine)
            graded = [h / 2 ** j for j in range(1, m + 1)] + [h / 2 ** m]  # sums to h, coarse end first
            out += graded if k == ka - 1 else graded[::-1]
        else:
            out.append(h)
    return Mesh(coarse.t0, np.array(out))


def max_intervals(coarse: Mesh, r: RefinementSettings) -> int:
    """The most intervals any refined mesh of ``coarse`` can have under ``r`` (the size of the
    store's padded arrays): the largest of the finest level's meshes over every window the
    snapping allows (every start node, the window's full width)."""
    if not r.enabled or not r.fine_steps:
        return coarse.n
    t, fine = coarse.nodes, float(min(r.fine_steps))
    width = float(r.window[0] + r.window[1])
    return max(impact_mesh(coarse, *window_nodes(coarse, float(ta), float(ta) + width), fine).n for ta in t[:-1])


def level_window(coarse: Mesh, igc: float, r: RefinementSettings) -> tuple[int, int]:
    """The refinement window (coarse node indices) of a landing whose level-0 IGC is ``igc`` (s)."""
    return window_nodes(coarse, igc - float(r.window[0]), igc + float(r.window[1]))


# ----------------------------------------------------------------------------- warm start transfer
def _node_weights(mesh: Mesh) -> np.ndarray:
    """Length (s) a node stands for: half of each adjacent interval."""
    h = mesh.steps
    return 0.5 * (np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]]))


def transfer(old: Mesh, new: Mesh, X: np.ndarray, U: np.ndarray, lam_x: np.ndarray | None = None,
             lam_g: np.ndarray | None = None, nx: int | None = None, nu: int | None = None):
    """Solution of ``old`` interpolated onto ``new`` (same horizon): states linearly at the new
    nodes, excitations linearly between interval midpoints, and, when given, IPOPT's multipliers.

    The dynamics rows are residuals I(x_mid, (x_{k+1} - x_k)/h, u) = 0 without a factor h, so
    their multipliers approximate h_k times the costate: they are interpolated as densities
    (lam / h) and multiplied by the new step. Bound multipliers of interior nodes and of the
    excitations scale the same way with the node's or interval's length; those of the first and
    last node (the boundary conditions) are copied. Returns (X, U, lam_x, lam_g) (multipliers None
    when not given)."""
    nx = X.shape[0] if nx is None else nx
    nu = U.shape[0] if nu is None else nu
    t_old, t_new = old.nodes, new.nodes
    m_old, m_new = old.midpoints, new.midpoints
    Xn = np.array([np.interp(t_new, t_old, row) for row in X])
    Un = np.array([np.interp(m_new, m_old, row) for row in U])
    if lam_x is None or lam_g is None:
        return Xn, Un, None, None
    N0, N1 = old.n, new.n
    Lg = np.asarray(lam_g)[:nx * N0].reshape((nx, N0), order="F") / old.steps[None, :]
    lam_g_new = (np.array([np.interp(m_new, m_old, row) for row in Lg]) * new.steps[None, :]).ravel(order="F")
    extra = np.asarray(lam_g)[nx * N0:]  # rows after the dynamics (none in OP_per): copied
    lx = np.asarray(lam_x)
    Lx = lx[:nx * (N0 + 1)].reshape((nx, N0 + 1), order="F")
    Lu = lx[nx * (N0 + 1):].reshape((nu, N0), order="F")
    w_old, w_new = _node_weights(old), _node_weights(new)
    dens = Lx[:, 1:-1] / w_old[None, 1:-1]
    Lx_new = np.empty((nx, N1 + 1))
    Lx_new[:, 0], Lx_new[:, -1] = Lx[:, 0], Lx[:, -1]
    if N0 > 1:
        Lx_new[:, 1:-1] = np.array([np.interp(t_new[1:-1], t_old[1:-1], row) for row in dens]) * w_new[None, 1:-1]
    else:
        Lx_new[:, 1:-1] = 0.0
    Lu_new = np.array([np.interp(m_new, m_old, row) for row in Lu / old.steps[None, :]]) * new.steps[None, :]
    return (Xn, Un, np.concatenate([Lx_new.ravel(order="F"), Lu_new.ravel(order="F")]),
            np.concatenate([lam_g_new, extra]))


# ----------------------------------------------------------------------------- convergence test
def deciding_peak(peak_acl) -> float:
    """The peak that classifies a landing: the larger knee's (N)."""
    return float(np.max(np.asarray(peak_acl, float)))


def relative_change(new: float, old: float, floor: float = 0.0) -> float:
    """|new - old| / max(|new|, floor)."""
    return abs(new - old) / max(abs(new), floor, 1e-300)


def peaks_change(new, old, floor: float = 0.0) -> float:
    """The largest change of a knee's peak between two levels relative to the new deciding peak
    (the larger knee's), or to ``floor`` (N) when that is smaller: max_k |new_k - old_k| / max(max(new), floor).
    Both knees count, so one knee's change cannot hide behind the other's (the deciding peak of
    two levels may come from different knees); a knee far below the other does not dominate."""
    n, o = np.asarray(new, float), np.asarray(old, float)
    return float(np.max(np.abs(n - o)) / max(float(np.max(np.abs(n))), floor, 1e-300))


def numerically_uncertain(peaks, errors, acl_threshold_n: float) -> bool:
    """True when the threshold test ``max(peaks) > acl_threshold_n`` could flip with each knee's peak
    anywhere in peak +- error (N): max(peak - error) <= acl_threshold_n < max(peak + error). A NaN
    peak or error (no estimate) counts as uncertain."""
    p, e = np.asarray(peaks, float), np.asarray(errors, float)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(e))):
        return True
    return bool(np.max(p - e) <= acl_threshold_n < np.max(p + e))


#: A stop rule: (level index, that level's Level) -> None to go on refining, or (knee errors N,
#: J2 error, reason) to stop there with those error bars (an envelope, not a measured change).
Settle = Callable[[int, "Level"], "tuple | None"]


def band_settle(env: Envelopes, threshold_n: float, band: tuple | None) -> Settle:
    """The study's stop rule: stop after level L when the class is settled within level L's
    envelope (:func:`skiacl.ocp.envelope.settled` against the threshold, or the certification
    band when certification is on); the error bars are then the envelope's
    (:func:`skiacl.ocp.envelope.envelope_errors`) and J2's, J2_L (1 - j2_ratio_L)."""
    def rule(j: int, lev: "Level"):
        e = env.of(j)
        if e is None or lev.status not in ("converged", "acceptable") or not settled(lev.peak_acl, e, threshold_n, band):
            return None
        ratio = _j2_ratio(env, j)
        j2err = abs(float(lev.j2)) * (1.0 - ratio) if ratio is not None else math.nan
        where = "the threshold" if band is None else "the certification band"
        return envelope_errors(lev.peak_acl, e, threshold_n), j2err, f"settled outside {where} at level {j}"
    return rule


def _j2_ratio(env: Envelopes, j: int) -> float | None:
    lv = env.levels[j] if 0 <= j < len(env.levels) else None
    return getattr(lv, "j2_ratio", None)


@dataclass
class Level:
    """One mesh level of a landing: its mesh, solve status and the quantities compared."""

    level: int
    fine_step: float  # s (the study step on level 0)
    intervals: int
    status: str
    iterations: int
    peak_acl: tuple  # N, (r, l)
    peak_time_after_igc: tuple  # s
    j2: float
    touchdown: float  # s
    cpu_seconds: float
    wall_seconds: float
    build_seconds: float = 0.0
    peak_change: float = math.nan  # largest knee peak change from the level before (peaks_change)
    j2_change: float = math.nan

    def describe(self) -> str:
        """One attempts entry: level, step, status, iterations, peaks, J2 and the changes."""
        return (f"level{self.level}:{self.fine_step * 1e3:g}ms:{self.intervals}iv:{self.status}:it={self.iterations}"
                f":peak={self.peak_acl[0]:.0f}/{self.peak_acl[1]:.0f}:J2={self.j2:.6g}"
                f":dpeak={self.peak_change:.3g}:dJ2={self.j2_change:.3g}")


@dataclass
class Refinement:
    """The outcome of a landing's refinement (``record`` is the last successful level's solve)."""

    levels: list = field(default_factory=list)
    record: object = None  # SolveRecord on the final mesh
    mesh: Mesh | None = None
    window: tuple = (0, 0)  # coarse node indices
    final_level: int = 0  # the level whose solve is ``record`` (0: the study mesh)
    converged: bool = False  # the last two levels agree within the tolerance
    peak_error: tuple = (math.nan, math.nan)  # N per knee, |P_L - P_{L-1}| (or the envelope's)
    j2_error: float = math.nan
    # the level after which the refinement stopped because its class was settled within the
    # level's envelope (peak_error and j2_error are then the envelope's); -1: refined to the end
    envelope_level: int = -1
    settle_reason: str = ""
    # OP_ref only (refine_reference): each solved level's (mesh, SolveRecord, duals), level 0 first,
    # the warm starts of a later pass over the same levels (not stored)
    solutions: list = field(default_factory=list)


class Refiner:
    """Refines OP_per landings of one :class:`~skiacl.ocp.perturbed.PerturbedProblem`: builds (and
    keeps, up to ``cache_size``) one transcription per refined mesh, solves each level."""

    def __init__(self, problem, r: RefinementSettings, log: Log = print):
        self.p, self.r, self.log = problem, r, log
        h_study = float(np.max(problem.mesh.steps))  # the study step (a first interval cut at t1 is shorter)
        for h in r.fine_steps:  # fail at build time, not at the first landing
            _halvings(h_study, float(h))
        self._cache: OrderedDict = OrderedDict()

    def transcription(self, mesh: Mesh) -> tuple[Transcription, float]:
        """OP_per's transcription on ``mesh`` (from the cache when built before) and its build seconds."""
        key = tuple(np.round(mesh.steps, 12))
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key], 0.0
        p = self.p
        tr = build_transcription(p.model, mesh, per_objective(p.model, p.s),
                                 ipopt_options={**p.s.ipopt_options(True, warm=self.r.warm_duals),
                                                **dict(self.r.level_ipopt or {})},
                                 derivatives=p.s.derivatives, codegen=p.s.codegen, log=self.log)
        self._cache[key] = tr
        while len(self._cache) > max(1, int(self.r.cache_size)):
            self._cache.popitem(last=False)
        return tr, tr.build_seconds

    def bounds(self, tr: Transcription, eps_rad: np.ndarray):
        """Variable bounds of OP_per(eps) on ``tr``'s mesh: the study mesh's first and last node
        bounds (the boundary conditions) with the interior guard bounds."""
        xl0, xh0 = self.p.state_bounds(eps_rad)
        n = tr.mesh.n
        xl = np.repeat(xl0[:, 1:2], n + 1, axis=1)
        xh = np.repeat(xh0[:, 1:2], n + 1, axis=1)
        xl[:, 0], xh[:, 0], xl[:, -1], xh[:, -1] = xl0[:, 0], xh0[:, 0], xl0[:, -1], xh0[:, -1]
        return tr.bounds(xl, xh)

    def refine(self, eps_rad: np.ndarray, rec0, lam0: tuple | None, cpu0: float, attempts: list,
               settle: "Settle | None" = None) -> Refinement:
        """Refine the level-0 solve ``rec0`` (a SolveRecord on the study mesh, multipliers ``lam0``,
        ``cpu0`` CPU seconds) of OP_per(eps). Never raises: a failed level ends the refinement
        and is recorded; the last successful level's solve is kept. ``settle`` (default: the
        study's :meth:`RefinementSettings.settle_rule`) may stop it after any level."""
        p, r = self.p, self.r
        settle = r.settle_rule() if settle is None else (settle or None)  # False: to the end
        out = Refinement(record=rec0, mesh=p.mesh)
        out.levels.append(_level(0, float(np.max(p.mesh.steps)), p.mesh.n, rec0, float(cpu0),
                                 float(rec0.wall_seconds), 0.0))
        if not rec0.ok or not np.isfinite(rec0.analysis.touchdown):
            return out
        ka, kb = level_window(p.mesh, float(rec0.analysis.touchdown), r)
        lam = [lam0]  # the previous level's multipliers (IPOPT's warm start of the next)

        def solve(j: int, mesh: Mesh, prev, prev_mesh: Mesh):
            tr, build = self.transcription(mesh)
            warm = lam[0] if (lam[0] is not None and r.warm_duals) else (None, None)
            X0, U0, lx, lg = transfer(prev_mesh, mesh, prev.X, prev.U, *warm, nx=p.model.nx, nu=p.model.nu)
            lbx, ubx = self.bounds(tr, eps_rad)
            try:
                sol = tr.solve(np.clip(tr.pack(X0, U0), lbx, ubx), lbx, ubx, lam_x0=lx, lam_g0=lg)
                rec = make_record(tr, sol, lbx, ubx, p.s.touchdown_threshold, attempts)
            except Exception as exc:  # recorded as a failed level, never raised
                attempts.append(f"level{j}:exception:{type(exc).__name__}: {exc}")
                return None, build
            lam[0] = (sol["lam_x"], sol["lam_g"])
            return rec, build

        def note(lev):
            attempts.append(lev.describe())

        out = _run_levels(out, p.mesh, (ka, kb), r, solve, note, settle or None)
        if out.envelope_level >= 0:
            attempts.append(f"envelope:level{out.envelope_level}:err={out.peak_error[0]:.0f}/{out.peak_error[1]:.0f}"
                            f":{out.settle_reason}")
        return out


def _level(j: int, h: float, intervals: int, rec, cpu: float, wall: float, build: float) -> Level:
    """The Level of a solve ``rec`` (SolveRecord) on a mesh of ``intervals`` with step ``h`` (s)."""
    an = rec.analysis
    return Level(j, float(h), int(intervals), rec.status, int(rec.iterations), tuple(float(v) for v in an.peak_acl),
                 tuple(float(v) for v in an.peak_time_after_igc), float(rec.objective), float(an.touchdown),
                 float(cpu), float(wall), float(build))


def _settled(out: Refinement, j: int, settle) -> bool:
    """Apply the stop rule after level ``j`` (its Level is ``out.levels[-1]``); True to stop."""
    if settle is None:
        return False
    got = settle(j, out.levels[-1])
    if got is None:
        return False
    errors, j2err, reason = got
    out.peak_error, out.j2_error = tuple(float(v) for v in errors), float(j2err)
    out.envelope_level, out.settle_reason, out.converged = int(j), str(reason), False
    return True


def _run_levels(out: Refinement, coarse: Mesh, window: tuple, r: RefinementSettings, solve, note,
                settle=None) -> Refinement:
    """The level loop of OP_per landings and of OP_ref: level j refines the coarse nodes
    ``window`` of ``coarse`` to ``r.fine_steps[j-1]`` and calls ``solve(j, mesh, prev, prev_mesh)``
    -> (SolveRecord or None on failure, build seconds), warm-started from the previous level
    ``prev`` on ``prev_mesh``; ``note(level)`` reports each solved level. It stops at a failed
    level or when peaks and J2 change by at most ``r.tolerance`` (:func:`peaks_change`). ``out``
    holds level 0 and is completed in place."""
    out.window = tuple(window)
    prev, prev_mesh = out.record, out.mesh
    if _settled(out, 0, settle):
        return out
    for j, h in enumerate(r.fine_steps, start=1):
        mesh = impact_mesh(coarse, window[0], window[1], float(h))
        c0, w0 = time.process_time(), time.perf_counter()
        rec, build = solve(j, mesh, prev, prev_mesh)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        if rec is None:
            out.levels.append(Level(j, float(h), mesh.n, "failed", -1, (math.nan,) * 2, (math.nan,) * 2,
                                    math.nan, math.nan, cpu, wall, float(build)))
            break
        lev, last = _level(j, h, mesh.n, rec, cpu, wall, build), out.levels[-1]
        lev.peak_change = peaks_change(lev.peak_acl, last.peak_acl, r.peak_floor)
        lev.j2_change = relative_change(lev.j2, last.j2)
        out.levels.append(lev)
        note(lev)
        if not rec.ok:
            break
        out.record, out.mesh, out.final_level = rec, mesh, j
        out.peak_error = tuple(abs(a - b) for a, b in zip(lev.peak_acl, last.peak_acl))
        out.j2_error = abs(lev.j2 - last.j2)
        prev, prev_mesh = rec, mesh
        if lev.peak_change <= r.tolerance and lev.j2_change <= r.tolerance:
            out.converged = True
            break
        if j < len(r.fine_steps) and _settled(out, j, settle):
            break
    return out


def resolve_reference(model, data, s, src_mesh: Mesh, src, mesh: Mesh, duals: tuple | None = None,
                      log: Log = print):
    """OP_ref solved on ``mesh`` from the solution ``src`` (a SolveRecord) on ``src_mesh``
    interpolated onto it (:func:`transfer`): primal only with OP_ref's cold options, or with
    ``duals`` (src's (lam_x, lam_g)) a primal-dual warm start. Returns the ReferenceSolution."""
    warm = duals if duals is not None else (None, None)
    X0, U0, lx, lg = transfer(src_mesh, mesh, src.X, src.U, *warm, nx=model.nx, nu=model.nu)
    return solve_reference(model, data, s, log=log, mesh=mesh, start=(X0, U0),
                           duals=None if lx is None else (lx, lg))


def refine_reference(model, data, ref, r: RefinementSettings, log: Log = print,
                     starts: list | None = None) -> Refinement:
    """OP_ref through the same levels and stop rule as an OP_per landing: each level refines the
    study mesh and re-solves the tracking problem from the previous level's solution (one solve
    per study). With ``reference_window: horizon`` (default) every interval is refined: OP_per
    takes its boundary conditions from OP_ref at t1 (in the air) and T (after the landing),
    outside any impact window, so the whole reference must converge; with ``impact`` only the
    window around the level-0 touchdown, as for OP_per. The compared cost is OP_ref's whole
    objective (J1 + J2). ``ref`` is the solved :class:`~skiacl.ocp.tracking.ReferenceSolution` on
    the study mesh (level 0).

    Without ``reference_warm_start`` a level starts from the previous level's primal solution
    with OP_ref's cold IPOPT options. With it, from its primal-dual solution (:func:`transfer`)
    with the warm-start options, and, given ``starts`` (an earlier pass's
    :attr:`Refinement.solutions` over a mesh differing by t1's node), level j from that pass's
    level j, which solved the same level of a nearly the same mesh. Never raises: a failed level
    ends the refinement and is recorded."""
    rec0 = ref.record
    out = Refinement(record=rec0, mesh=ref.mesh)
    out.levels.append(_level(0, float(np.max(ref.mesh.steps)), ref.mesh.n, rec0, math.nan,
                             float(rec0.wall_seconds), float(ref.build_seconds)))
    out.solutions.append((ref.mesh, rec0, ref.duals))
    if not rec0.ok or not np.isfinite(ref.touchdown):
        return out
    window = (0, ref.mesh.n) if r.reference_window == "horizon" else level_window(ref.mesh, float(ref.touchdown), r)
    warm = bool(r.reference_warm_start)
    lam = [ref.duals]

    def solve(j: int, mesh: Mesh, prev, prev_mesh: Mesh):
        src_mesh, src, duals = prev_mesh, prev, lam[0]
        if warm and starts and j < len(starts) and starts[j][2] is not None:
            src_mesh, src, duals = starts[j]
        try:
            sol = resolve_reference(model, data, ref.settings, src_mesh, src, mesh, duals if warm else None, log)
        except Exception as exc:  # no touchdown, a build failure: a failed level, never raised
            log(f"OP_ref level {j}: {type(exc).__name__}: {exc}")
            return None, 0.0
        lam[0] = sol.duals
        out.solutions.append((mesh, sol.record, sol.duals))
        return sol.record, sol.build_seconds

    return _run_levels(out, ref.mesh, window, r, solve, lambda lev: log(f"OP_ref {lev.describe()}"))
