"""Certification: the lowest-J2 solution for the landings whose class the choice of optimum can change.

OP_per is the landing of lowest J2 (method.md); the study's solve path reaches one local optimum.
Far from the threshold the choice of optimum does not change a landing's class; near it, it can
(``bench/certify_band.py`` measures how far a lower-J2 optimum moves the peak). A landing is
certified when

* its reported deciding peak P lies in the band ``lo T <= P <= hi T`` (``study.certify.band``,
  ratios to the threshold T), or
* its class could flip within its mesh error (:func:`skiacl.ocp.refine.numerically_uncertain`),
  when ``study.certify.uncertain`` is on.

A certified landing is solved again from each of the audit's starts (:mod:`skiacl.ocp.audit`); the
study reports the solution of lowest J2 (J2 of the reported, refined solution). A start replaces
the study path's solution (the branch) only when its J2 is lower by more than :data:`SAME_J2`
(relative: IPOPT's tolerance, the audit's rule). A *tie* is another converged solution within
:data:`SAME_J2` of the lowest J2 whose class differs: the data cannot say which class the landing
has, so it is flagged and counted in the fraction's numerical bounds.

Nothing is dropped: the landing's ``attempts`` keep its own path's entries, then one
``certify_<name>:<status>:J2=..:acl=<r>/<l>:err=<r>/<l>:it=..`` entry per solution (the branch
first, forces in N), then ``certified:<name>`` (the solution reported) and, for a tie,
``certify_tie:<name>,<name>``.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .audit import SAME_J2
from .refine import numerically_uncertain

__all__ = ["SAME_J2", "in_band", "needs_certification", "choose", "entry", "certified_result", "Choice"]

OK = ("converged", "acceptable")


def in_band(peaks: Sequence[float], threshold: float, band: Sequence[float]) -> bool:
    """Whether the deciding peak max(peaks) (N) lies in [band[0] T, band[1] T]."""
    p = float(np.max(np.asarray(peaks, float)))
    lo, hi = (float(v) for v in band)
    return bool(np.isfinite(p) and lo * threshold <= p <= hi * threshold)


def _errors(res) -> np.ndarray:
    rf = res.refinement
    return np.asarray(rf.peak_error, float) if rf is not None else np.full(2, np.nan)


def needs_certification(res, threshold: float, band: Sequence[float], uncertain: bool = True) -> bool:
    """Whether landing ``res`` (a LandingResult) is certified: its solve converged and its deciding
    peak is in the band, or (``uncertain``, refined study) its class could flip within its mesh
    error. A failed landing is not: it is excluded from the fraction, and no start is compared."""
    fin = res.final
    if not (res.record.ok and fin.ok):
        return False
    peaks = np.asarray(fin.analysis.peak_acl, float)
    if in_band(peaks, threshold, band):
        return True
    return bool(uncertain and res.refinement is not None
                and numerically_uncertain(peaks, _errors(res), threshold))


def entry(name: str, res) -> str:
    """A solution's ``attempts`` entry (see the module docstring)."""
    fin = res.final
    status = fin.status if res.record.ok else res.record.status
    r, l = (float(v) for v in fin.analysis.peak_acl)
    er, el = (float(v) for v in _errors(res))
    return (f"certify_{name}:{status}:J2={float(fin.objective):.10g}:acl={r:.8g}/{l:.8g}"
            f":err={er:.6g}/{el:.6g}:it={int(res.iterations)}")


@dataclass
class Choice:
    """The outcome of a certification: the reported solution's name, and the tie (names of the
    solutions of equal J2 and different class, the chosen one first; empty without one)."""

    chosen: str
    tie: list = field(default_factory=list)


def choose(cands: Mapping[str, tuple], threshold: float, same_j2: float = SAME_J2) -> Choice:
    """The lowest-J2 solution of ``cands`` (name -> (status, J2, deciding peak N), the branch
    first): the converged solution of lowest J2, which replaces the branch only when its J2 is
    lower than the branch's by more than ``same_j2`` relative, or the branch failed (the audit's
    rule, :func:`skiacl.study.audit.audit_summary`); the tie as in the module docstring."""
    names = list(cands)
    ok = [n for n in names if cands[n][0] in OK]
    best = names[0]
    if ok:
        low = min(ok, key=lambda n: cands[n][1])
        b_st, b_j2, _ = cands[best]
        if b_st not in OK or cands[low][1] < b_j2 * (1.0 - same_j2):
            best = low
    b_st, b_j2, b_p = cands[best]
    tie = []
    if b_st in OK:
        tie = [n for n in ok if n != best and abs(cands[n][1] - b_j2) <= same_j2 * abs(b_j2)
               and (cands[n][2] > threshold) != (b_p > threshold)]
    return Choice(best, [best] + tie if tie else [])


def certified_result(branch, solved: Mapping[str, object], threshold: float, same_j2: float = SAME_J2):
    """The landing the study reports after certification: the lowest-J2 of ``branch`` (the study
    path's LandingResult) and ``solved`` (start name -> LandingResult), as a LandingResult whose
    record carries every solution's entry in ``attempts`` and every solve's IPOPT iterations and
    wall time; its ``certification`` is the :class:`Choice`."""
    results = {"branch": branch, **dict(solved)}
    cands = {n: ((r.final.status if r.record.ok else r.record.status), float(r.final.objective),
                 float(np.max(np.asarray(r.final.analysis.peak_acl, float)))) for n, r in results.items()}
    choice = choose(cands, threshold, same_j2)
    win = results[choice.chosen]
    rec = copy.copy(win.record)
    own = list(branch.record.attempts or [])
    rec.attempts = own + [entry(n, r) for n, r in results.items()] + [f"certified:{choice.chosen}"] + (
        [f"certify_tie:{','.join(choice.tie)}"] if choice.tie else [])
    others = [r for n, r in results.items() if n != choice.chosen]
    rec.iterations = int(win.record.iterations) + sum(max(0, int(r.iterations)) for r in others)
    rec.wall_seconds = float(win.record.wall_seconds) + sum(float(r.record.wall_seconds) for r in others)
    out = copy.copy(win)
    out.index, out.eps_deg, out.record = branch.index, branch.eps_deg, rec
    out.certification = choice
    return out
