"""The classification-stability audit's sample and its summary (the solves: skiacl.ocp.multistart).

Sample: landing i draws u_i ~ U(0, 1) from its own stream ``SeedSequence(seed, spawn_key=(i, 1))``
(the perturbation of landing i uses ``spawn_key=(i,)``, so the two never share numbers); the
audit takes the k landings with the smallest u_i, k = min(n, max(min_landings, ceil(fraction n))).
The sample therefore depends on (seed, n, fraction, min_landings) only, never on the sharding.

Summary (:func:`audit_summary`, in ``summary.json`` under ``audit_*``): for every audited landing
whose own (branch) solution converged, the lowest J2 over that solution and the converged
starts; how often the class (injury prone or not at the threshold) of the branch solution differs
from the lowest-J2 solution's, with its Clopper-Pearson interval; how often the branch solution is
not the lowest J2, and by how much (relative excess of J2).
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from ..ocp.multistart import SAME_J2  # two J2 closer than this (relative) are one optimum
from .attempts import solution_entries
from .classify import OK_STATUS, clopper_pearson

__all__ = ["audit_sample", "parse_audit", "audit_records", "audit_summary"]


def audit_sample(seed: int, n: int, fraction: float, min_landings: int) -> list[int]:
    """Global indices of the audited landings (sorted): the k landings with the smallest u_i."""
    n = int(n)
    if not 0.0 <= float(fraction) <= 1.0:
        raise ValueError(f"study.audit.fraction = {fraction}: expected a number in [0, 1]")
    if int(min_landings) < 0:
        raise ValueError(f"study.audit.min_landings = {min_landings}: expected an integer >= 0")
    k = min(n, max(int(min_landings), math.ceil(float(fraction) * n)))
    if k == 0:
        return []
    u = np.array([np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(i, 1))).random()
                  for i in range(n)])
    return sorted(int(i) for i in np.argsort(u, kind="stable")[:k])


def parse_audit(attempts: str) -> list[dict]:
    """The audit entries of one landing's ``attempts`` (joined with ";") as dicts: start, status,
    J2, peak ACL right and left (N), iterations."""
    return [{"start": start, **sol} for start, sol in solution_entries(attempts, "audit")]


def audit_records(df, acl_threshold_n: float) -> list[dict]:
    """Per audited landing (rows of the landing table with audit entries): the branch solution
    (the landing's own: status, J2, peaks, class) and each start's, with its class at
    ``acl_threshold_n`` (N; None when the start failed)."""
    rows = []
    for _, r in df.iterrows():
        starts = parse_audit(r["attempts"])
        if not starts:
            continue
        for st in starts:
            st["injury_prone"] = (bool(max(st["peak_acl_r"], st["peak_acl_l"]) > acl_threshold_n)
                                  if st["status"] in OK_STATUS else None)
        ok = str(r["status"]) in OK_STATUS
        branch = {"start": "branch", "status": str(r["status"]), "j2": float(r["objective"]),
                  "peak_acl_r": float(r["peak_acl_r"]), "peak_acl_l": float(r["peak_acl_l"]),
                  "iterations": int(r["iterations"]),
                  "injury_prone": bool(max(r["peak_acl_r"], r["peak_acl_l"]) > acl_threshold_n) if ok else None}
        rows.append({"index": int(r["index"]), "branch": branch, "starts": starts})
    return rows


def audit_summary(records: Sequence[Mapping], confidence: float = 0.95) -> dict:
    """The audit's figures for ``summary.json`` (see the module docstring). Landings whose branch
    solution failed are counted (``audit_n_branch_failed``) but not compared."""
    compared, differs, beaten, excess, differing = 0, 0, 0, [], []
    for rec in records:
        b = rec["branch"]
        if b["status"] not in OK_STATUS:
            continue
        cands = [b] + [s for s in rec["starts"] if s["status"] in OK_STATUS]
        best = min(cands, key=lambda c: c["j2"])
        compared += 1
        if best is not b and best["j2"] < b["j2"] * (1.0 - SAME_J2):
            beaten += 1
            excess.append(b["j2"] / best["j2"] - 1.0)
            if best["injury_prone"] != b["injury_prone"]:
                differs += 1
                differing.append(int(rec["index"]))
    frac, lo, hi = clopper_pearson(differs, compared, confidence)
    return {"audit_n": len(records), "audit_n_compared": compared,
            "audit_n_branch_failed": len(records) - compared,
            "audit_starts": sorted({s["start"] for r in records for s in r["starts"]}),
            "audit_class_differs": differs, "audit_class_differs_indices": differing,
            "audit_class_differs_fraction": frac,
            "audit_class_differs_ci_low": lo, "audit_class_differs_ci_high": hi,
            "audit_class_agreement": (1.0 - frac) if compared else float("nan"),
            "audit_branch_not_lowest_j2": beaten,
            "audit_j2_excess_median": float(np.median(excess)) if excess else 0.0,
            "audit_j2_excess_max": float(np.max(excess)) if excess else 0.0,
            "audit_same_j2_tolerance": SAME_J2, "audit_confidence": float(confidence),
            "audit_records": list(records)}
