"""Multi-start solves of the classification-stability audit: a landing solved again from other starts.

OP_per has several local optima (docs/method/limitations.md), so a landing's classification can be a
property of the solver's path. The audit re-solves a seeded sample of the landings
(:func:`skiacl.study.audit.audit_sample`) from each of these starts and records J2, the peak ACL
forces and the status of each, next to the study's own solution:

* ``kinematic``: the warm start from OP_per(0)'s primal-dual solution with the kinematic guess's
  offsets, then the homotopy fallback;
* ``reference``: OP_ref's trajectory with the kinematic guess, primal only, a cold IPOPT start;
* ``adaptive``: the warm start from OP_per(0) with IPOPT's adaptive barrier (``mu_strategy: adaptive``).

The one that is the study's own path (``ocp.warm_start_from`` without continuation or extra
starts) is not repeated (:func:`repeats_main_path`).

Each start's result is one entry of the landing's ``attempts``
(``audit_<start>:<status>:J2=<J2>:acl=<right>/<left>:it=<iterations>``, forces in N), which
:func:`skiacl.study.audit.parse_audit` reads back.
"""
from __future__ import annotations

import copy
from typing import Callable, Sequence

import numpy as np

from .perturbed import PerturbedProblem
from .settings import OcpSettings

__all__ = ["AUDIT_STARTS", "SAME_J2", "start_settings", "audit_entry", "Auditor"]

AUDIT_STARTS = ("kinematic", "reference", "adaptive")
SAME_J2 = 1e-3  # two J2 values closer than this (relative) are one optimum to IPOPT's tolerance
Log = Callable[[str], None]


def start_settings(s: OcpSettings, start: str) -> OcpSettings:
    """The OP_per settings of one audit start (see the module docstring); never with continuation
    or extra starts (each start is one independent path)."""
    out = copy.deepcopy(s)
    out.continuation = dict(out.continuation, enabled=False)
    out.extra_starts = []
    if start == "kinematic":
        out.warm_start_from, out.per_guess = "op_per_0", "kinematic"
    elif start == "reference":
        out.warm_start_from, out.per_guess = "reference", "kinematic"
    elif start == "adaptive":
        out.warm_start_from, out.per_guess = "op_per_0", "kinematic"
        out.ipopt_warm = dict(out.ipopt_warm, mu_strategy="adaptive")
    else:
        raise ValueError(f"study.audit.starts: unknown start {start!r}; expected some of {list(AUDIT_STARTS)}")
    return out


def audit_entry(start: str, rec) -> str:
    """One start's result as an ``attempts`` entry: status, J2, peak ACL right/left (N), iterations."""
    r, l = (float(v) for v in rec.analysis.peak_acl)
    return f"audit_{start}:{rec.status}:J2={rec.objective:.10g}:acl={r:.8g}/{l:.8g}:it={rec.iterations}"


#: the start that is the study's own path for each ``ocp.warm_start_from``
MAIN_PATH_START = {"op_per_0": "kinematic", "reference": "reference"}


def repeats_main_path(s: OcpSettings, start: str) -> bool:
    """True when ``start`` is the study's own solve path (``kinematic`` for the warm start from
    OP_per(0), ``reference`` for the start from OP_ref's trajectory, each with the kinematic
    guess, while the continuation and extra starts are off): its result would be the landing's
    own, so it is not solved again."""
    return (start == MAIN_PATH_START.get(s.warm_start_from) and not s.continuation.get("enabled")
            and not s.extra_starts and s.per_guess == "kinematic")


class Auditor:
    """Solves one landing from each audit start; each start's OP_per is built on first use and
    shares the study problem's OP_per(0) solution (``base``)."""

    def __init__(self, model, ref, s: OcpSettings, starts: Sequence[str], base=None, log: Log | None = None):
        self.model, self.ref, self.s, self.base = model, ref, s, base
        self.starts = [st for st in starts if not repeats_main_path(s, st)]
        for st in starts:
            start_settings(s, st)  # unknown names fail here, before any solve
        self.log = log or (lambda _m: None)
        self._problems: dict = {}

    def problem(self, start: str):
        """The (cached) OP_per of one start."""
        if start not in self._problems:
            ss = start_settings(self.s, start)
            base = self.base if ss.warm_start_from == "op_per_0" else None
            self._problems[start] = PerturbedProblem(self.model, self.ref, ss, log=self.log, base=base)
        return self._problems[start]

    def solve_results(self, eps_deg: np.ndarray, index: int = -1, starts: Sequence[str] | None = None,
                      settle=None) -> dict:
        """Start name -> LandingResult of one landing (eps in deg, POSTURE order), for ``starts``
        (default: all of this auditor's; a start that repeats the study's path is skipped);
        ``settle``: the refinement's stop rule for every start (:meth:`PerturbedProblem.solve`)."""
        out = {}
        for st in (self.starts if starts is None else [s for s in starts if s in self.starts]):
            out[st] = self.problem(st).solve(np.asarray(eps_deg, float), index=index, settle=settle)
        return out

    def entries(self, results: dict, index: int = -1) -> list[str]:
        """The ``attempts`` entries of solved starts (name -> LandingResult), compared on each
        start's reported solution (its last refinement level, like the landing's)."""
        out = []
        for st, res in results.items():
            rec = copy.copy(res.final)
            rec.iterations = res.iterations
            out.append(audit_entry(st, rec))
            self.log(f"audit of landing {index}, start {st}: {out[-1]}")
        return out

    def solve(self, eps_deg: np.ndarray, index: int = -1) -> list[str]:
        """The ``attempts`` entries of every start for one landing (eps in deg, POSTURE order)."""
        return self.entries(self.solve_results(eps_deg, index), index)
