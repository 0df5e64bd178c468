"""Certification: the lowest-J2 solution for the landings whose class the choice of optimum can change.

OP_per is the landing of lowest J2 (docs/method/study.md, Step 2); the study's solve path reaches one local optimum.
Far from the threshold the choice of optimum does not change a landing's class; near it, it can
(``bench/certify_band.py`` measures how far a lower-J2 optimum moves the peak). A landing is
certified when

* its reported deciding peak P lies in the band ``lo T <= P <= hi T`` (``study.certify.band``,
  ratios to the threshold T), or
* its class could flip within its mesh error (:func:`skiacl.ocp.refine.numerically_uncertain`),
  when ``study.certify.uncertain`` is on.

A certified landing is solved again from each of the audit's starts (:mod:`skiacl.ocp.multistart`); the
study reports the solution of lowest J2 (J2 of the reported, refined solution). A start replaces
the study path's solution (the branch) only when its J2 is lower by more than :data:`SAME_J2`
(relative: IPOPT's tolerance, the audit's rule). A *tie* is another converged solution whose J2
is indistinguishable from the reported one's and whose class differs: the data cannot say which
class the landing has, so it is flagged and counted in the fraction's numerical bounds. Two J2
are indistinguishable when they differ by at most :data:`SAME_J2` x |J2| plus, with
``study.certify.tie_mesh_error`` (default), both solutions' J2 mesh errors (the change of J2
between their last two mesh levels, :attr:`skiacl.ocp.refine.Refinement.j2_error`): each
solution is refined on a mesh of its own, so two J2 closer than their discretisation errors do
not say which optimum is lower (``bench/optimum_spread.py`` measured such pairs of different
class that the tolerance alone missed). The same rule tells the noise floor's runs' optima
apart (:func:`skiacl.study.paired.same_optimum`).

The study certifies in a job of its own after each shard (``rule certify``,
:func:`skiacl.jobs.montecarlo.run_certify`): it reads the stored landings as :class:`Branch` rows,
solves the certified ones from the starts and rewrites the shard with the chosen solutions, so
the shards' solves do not depend on the threshold or on the certification settings, and a
variant that changes only those reuses them.

Nothing is dropped: the landing's ``attempts`` keep its own path's entries, then one
``certify_<name>:<status>:J2=..:acl=<r>/<l>:err=<r>/<l>:j2err=..[:lv=..]:it=..`` entry per solution
(the branch first, forces in N; ``j2err`` its J2 mesh error, absent from entries written before it
was recorded; ``lv`` a start's levels, ``<J2>/<r>/<l>/<iterations>`` each, comma-separated, since
0.12.0: the branch's levels are its own ``level<L>`` entries), then ``certified:<name>`` (the solution reported) and, for a tie,
``certify_tie:<name>,<name>``.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .envelope import envelope_errors
from .multistart import SAME_J2
from .records import OK_STATUS
from .refine import numerically_uncertain

__all__ = ["SAME_J2", "Branch", "Certified", "Choice", "in_band", "needs_certification", "j2_screen",
           "indistinguishable",
           "choose", "entry", "certify", "certified_landing", "certified_result"]



def in_band(peaks: Sequence[float], acl_threshold_n: float, band: Sequence[float]) -> bool:
    """Whether the deciding peak max(peaks) (N) lies in [band[0] T, band[1] T]."""
    p = float(np.max(np.asarray(peaks, float)))
    lo, hi = (float(v) for v in band)
    return bool(np.isfinite(p) and lo * acl_threshold_n <= p <= hi * acl_threshold_n)


def _errors(res) -> np.ndarray:
    rf = res.refinement
    return np.asarray(rf.peak_error, float) if rf is not None else np.full(2, np.nan)


def _j2_error(res) -> float:
    rf = res.refinement
    return float(rf.j2_error) if rf is not None else float("nan")


@dataclass(frozen=True)
class Branch:
    """The study path's landing as certification sees it: what its shard stores (status of the
    study-mesh solve, J2 and deciding peaks (N) of the reported, refined solution, each knee's
    mesh error (N, NaN without refinement), IPOPT iterations and wall seconds of every solve so
    far, the attempts, whether it was refined, J2's mesh error (NaN without refinement))."""

    index: int
    status: str
    objective: float
    peaks: tuple
    errors: tuple
    iterations: int
    wall_seconds: float
    attempts: tuple
    refined: bool
    objective_error: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status in OK_STATUS

    @classmethod
    def of(cls, res) -> "Branch":
        """The branch of an in-memory LandingResult."""
        fin = res.final
        return cls(int(res.index), fin.status if res.record.ok else res.record.status, float(fin.objective),
                   tuple(float(v) for v in fin.analysis.peak_acl), tuple(float(v) for v in _errors(res)),
                   int(res.iterations), float(res.record.wall_seconds), tuple(res.record.attempts or ()),
                   res.refinement is not None, _j2_error(res))

    @classmethod
    def from_row(cls, row: Mapping) -> "Branch":
        """The branch of a stored landing (a row of :func:`skiacl.study.store.read_landings`)."""
        err = (float(row["peak_error_r"]), float(row["peak_error_l"]))
        att = str(row["attempts"])
        return cls(int(row["index"]), str(row["status"]), float(row["objective"]),
                   (float(row["peak_acl_r"]), float(row["peak_acl_l"])), err, int(row["iterations"]),
                   float(row["wall_seconds"]), tuple(att.split(";")) if att else (),
                   int(row["mesh_levels"]) > 0 or bool(np.all(np.isfinite(err))),
                   float(row.get("objective_error", float("nan"))))

    def entry(self) -> str:
        """Its ``certify_branch:...`` entry (see the module docstring)."""
        return _entry("branch", self.status, self.objective, self.peaks, self.errors, self.iterations,
                      self.objective_error)


def needs_certification(branch: "Branch", acl_threshold_n: float, band: Sequence[float],
                        uncertain: bool = True, failed: bool = False) -> bool:
    """Whether the landing (a :class:`Branch`; a LandingResult is converted) is certified: its
    solve converged and its deciding peak is in the band, or (``uncertain``, refined study) its
    class could flip within its mesh error; or (``failed``) its solve failed, so that the starts
    may find the solution its own path did not before it is excluded from the fraction."""
    b = branch if isinstance(branch, Branch) else Branch.of(branch)
    if not b.ok:
        return bool(failed)
    if in_band(b.peaks, acl_threshold_n, band):
        return True
    return bool(uncertain and b.refined and numerically_uncertain(b.peaks, b.errors, acl_threshold_n))


def j2_screen(branch: "Branch", envelopes, same_j2: float = SAME_J2):
    """The stop rule (:data:`skiacl.ocp.refine.Settle`) of a certification start: stop refining
    it after level L when even the lowest J2 its refinement could still reach, J2_L r_L (r_L the
    level's ``j2_ratio``, the smallest J2_last / J2_L measured), is above the branch's J2 by more
    than :func:`indistinguishable` allows with both mesh errors (the start's bounded by
    J2_L (1 - r_L)): it can then neither replace the branch nor tie with it, and its finer levels
    would change nothing that is reported. None (refine every start to the end) without
    envelopes, or when the branch failed."""
    if envelopes is None or not branch.ok or not np.isfinite(branch.objective):
        return None
    err_b = float(branch.objective_error) if np.isfinite(branch.objective_error) else 0.0
    j2_b = float(branch.objective)

    def rule(j: int, lev):
        env = envelopes.of(j)
        r = getattr(env, "j2_ratio", None)
        if env is None or r is None or lev.status not in OK_STATUS or not np.isfinite(lev.j2):
            return None
        j2 = float(lev.j2)
        err_s = abs(j2) * (1.0 - float(r))
        if j2 * float(r) - j2_b <= same_j2 * abs(j2_b) + err_b + err_s:
            return None
        return (envelope_errors(lev.peak_acl, env, float("inf")), err_s,
                f"cannot reach the branch's J2 {j2_b:.6g} from level {j} (J2 {j2:.6g}, ratio {float(r):g})")
    return rule


def _entry(name: str, status: str, j2: float, peaks, errors, iterations: int, j2_error: float,
           levels=()) -> str:
    r, l = (float(v) for v in peaks)
    er, el = (float(v) for v in errors)
    lv = ",".join(f"{float(v.j2):.8g}/{float(v.peak_acl[0]):.6g}/{float(v.peak_acl[1]):.6g}/{int(v.iterations)}"
                  for v in levels)
    return (f"certify_{name}:{status}:J2={float(j2):.10g}:acl={r:.8g}/{l:.8g}"
            f":err={er:.6g}/{el:.6g}:j2err={float(j2_error):.6g}{f':lv={lv}' if lv else ''}:it={int(iterations)}")


def entry(name: str, res) -> str:
    """A start's solution's ``attempts`` entry (see the module docstring), with each mesh level it
    solved (``lv``: J2, peaks right/left in N and iterations per level, level 0 first; absent
    without refinement), so that how the starts rank on each level can be measured from a run."""
    b = Branch.of(res)
    levels = res.refinement.levels if res.refinement is not None else ()
    return _entry(name, b.status, b.objective, b.peaks, b.errors, b.iterations, b.objective_error, levels)


@dataclass
class Choice:
    """The outcome of a certification: the reported solution's name, and the tie (names of the
    solutions of equal J2 and different class, the chosen one first; empty without one)."""

    chosen: str
    tie: list = field(default_factory=list)


def indistinguishable(j2_a, j2_b, err_a=0.0, err_b=0.0, same_j2: float = SAME_J2):
    """Whether two J2 values (1) are one optimum to the solver's tolerance and the meshes'
    resolution: |J2_a - J2_b| <= same_j2 |J2_a| + |err_a| + |err_b| (errors: each solution's J2
    mesh error; NaN counts as 0, an unrefined solution). Scalars give a bool; arrays (elementwise,
    e.g. two runs' landings) a boolean array."""
    a, b = np.asarray(j2_a, float), np.asarray(j2_b, float)
    e = np.nan_to_num(np.abs(np.asarray(err_a, float))) + np.nan_to_num(np.abs(np.asarray(err_b, float)))
    out = np.abs(b - a) <= same_j2 * np.abs(a) + e
    return bool(out) if out.ndim == 0 else out


def choose(cands: Mapping[str, tuple], acl_threshold_n: float, same_j2: float = SAME_J2,
           mesh_error: bool = True) -> Choice:
    """The lowest-J2 solution of ``cands`` (name -> (status, J2, deciding peak N[, J2 mesh
    error]), the branch first): the converged solution of lowest J2, which replaces the branch
    only when its J2 is lower than the branch's by more than ``same_j2`` relative, or the branch
    failed (the audit's rule, :func:`skiacl.study.audit.audit_summary`); the tie as in the module
    docstring: another converged solution of the other class whose J2 is
    :func:`indistinguishable` from the reported one's, with both J2 mesh errors when
    ``mesh_error`` (a candidate without one counts 0)."""
    names = list(cands)
    ok = [n for n in names if cands[n][0] in OK_STATUS]
    best = names[0]
    if ok:
        low = min(ok, key=lambda n: cands[n][1])
        b_st, b_j2 = cands[best][:2]
        if b_st not in OK_STATUS or cands[low][1] < b_j2 * (1.0 - same_j2):
            best = low
    b_st, b_j2, b_p = cands[best][:3]
    err = {n: (float(c[3]) if mesh_error and len(c) > 3 else 0.0) for n, c in cands.items()}
    tie = []
    if b_st in OK_STATUS:
        tie = [n for n in ok if n != best and indistinguishable(b_j2, cands[n][1], err[best], err[n], same_j2)
               and (cands[n][2] > acl_threshold_n) != (b_p > acl_threshold_n)]
    return Choice(best, [best] + tie if tie else [])


@dataclass
class Certified:
    """A certification's outcome: the :class:`Choice`; the chosen start's LandingResult (None when
    the branch stays); the landing's attempts, IPOPT iterations and wall seconds, every solve
    counted."""

    choice: Choice
    winner: object
    attempts: list
    iterations: int
    wall_seconds: float


def certify(branch: Branch, solved: Mapping[str, object], acl_threshold_n: float,
            same_j2: float = SAME_J2, mesh_error: bool = True) -> Certified:
    """Compare the branch with the starts' solutions ``solved`` (name -> LandingResult) and pick
    the lowest-J2 one (:func:`choose`; ``mesh_error``: ties within both J2 mesh errors)."""
    cands = {"branch": (branch.status, branch.objective, float(np.max(branch.peaks)), branch.objective_error)}
    for n, r in solved.items():
        b = Branch.of(r)
        cands[n] = (b.status, b.objective, float(np.max(b.peaks)), b.objective_error)
    choice = choose(cands, acl_threshold_n, same_j2, mesh_error)
    attempts = list(branch.attempts) + [branch.entry()] + [entry(n, r) for n, r in solved.items()] + \
        [f"certified:{choice.chosen}"] + ([f"certify_tie:{','.join(choice.tie)}"] if choice.tie else [])
    its = [max(0, branch.iterations)] + [max(0, int(r.iterations)) for r in solved.values()]
    wall = [branch.wall_seconds] + [float(r.record.wall_seconds) for r in solved.values()]
    return Certified(choice, None if choice.chosen == "branch" else solved[choice.chosen], attempts,
                     int(sum(its)), float(sum(wall)))


def _as_reported(res, c: Certified, index: int, eps_deg) -> object:
    """``res`` (a LandingResult) under the landing's index and perturbation (deg), with the
    landing's attempts and every solve's iterations and wall time; ``certification`` the Choice."""
    rec = copy.copy(res.record)
    rec.attempts = list(c.attempts)
    own = int(res.iterations) - int(res.record.iterations)  # its refinement levels, counted by res
    rec.iterations = c.iterations - own
    rec.wall_seconds = c.wall_seconds
    out = copy.copy(res)
    out.index, out.eps_deg, out.record = int(index), np.asarray(eps_deg, float), rec
    out.certification = c.choice
    return out


def certified_landing(c: Certified, branch: Branch, eps_deg) -> object:
    """The LandingResult the study stores for a certification won by a start (``c.winner``): the
    start's solution under the landing's index and perturbation (deg), with the landing's attempts
    and every solve's iterations and wall time; its ``certification`` is the Choice."""
    return _as_reported(c.winner, c, branch.index, eps_deg)


def certified_result(branch, solved: Mapping[str, object], acl_threshold_n: float, same_j2: float = SAME_J2,
                     mesh_error: bool = True):
    """In memory: the LandingResult reported after certifying ``branch`` (the study path's
    LandingResult) against ``solved`` (start name -> LandingResult); ``certification`` is the
    :class:`Choice`. (The study's certify job works on stored landings: :func:`certify`.)"""
    b = Branch.of(branch)
    c = certify(b, solved, acl_threshold_n, same_j2, mesh_error)
    return _as_reported(branch if c.winner is None else c.winner, c, branch.index, branch.eps_deg)
