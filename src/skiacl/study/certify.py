"""The certification's figures for ``summary.json`` (the solves: :mod:`skiacl.ocp.certify`).

A certified landing's ``attempts`` hold one ``certify_<name>:...`` entry per solution compared
(the branch, i.e. the study path's own, first) and ``certified:<name>``, the one reported. From
them the landing table *before* certification is rebuilt (:func:`before_table`: each certified
landing's status, J2, peaks and errors are its branch's), so the study reports the injury-prone
fraction before and after, each with its sampling interval and numerical bounds, and the
landings whose class certification changed.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from .attempts import solution_entries
from .classify import classify, numerical_bounds, summary

__all__ = ["parse_certify", "before_table", "certify_summary"]


def parse_certify(attempts: str) -> tuple[dict, str | None]:
    """(name -> solution, the reported name) from one landing's ``attempts`` (joined with ";");
    each solution has status, j2, peak_acl_r, peak_acl_l, peak_error_r, peak_error_l (N) and
    iterations. ({}, None) for a landing that was not certified."""
    sols = dict(solution_entries(attempts, "certify"))
    chosen = None
    for a in str(attempts).split(";"):
        if a.startswith("certified:"):
            chosen = a.split(":", 1)[1]
    return sols, chosen


def before_table(df: pd.DataFrame) -> pd.DataFrame:
    """The landing table as the study path solved it: each certified landing's status, objective,
    peaks and peak errors replaced by its branch entry's (other columns, e.g. the posture at IGC,
    stay the reported solution's; the fraction and its bounds need only these)."""
    out = df.copy()
    if "certified" not in out:
        return out
    for j in out.index[out["certified"].to_numpy(bool)]:
        sols, _ = parse_certify(out.at[j, "attempts"])
        b = sols.get("branch")
        if b is None:
            raise ValueError(f"landing {out.at[j, 'index']}: certified, but its attempts hold no "
                             "certify_branch entry")
        out.at[j, "status"], out.at[j, "objective"] = b["status"], b["j2"]
        for k in ("peak_acl_r", "peak_acl_l", "peak_error_r", "peak_error_l"):
            out.at[j, k] = b[k]
        out.at[j, "certify_tie"] = False
    return out


def certify_summary(df: pd.DataFrame, acl_threshold_n: float, confidence: float = 0.95,
                    also_uncertain: Sequence[int] = ()) -> dict:
    """The certification fields of ``summary.json``: counts and indices of the certified
    landings, those whose reported solution and whose class it changed, the ties, and the
    injury-prone fraction before certification (``certify_before_*``: count, fraction, its
    Clopper-Pearson interval and its numerical bounds with ``also_uncertain``, as the study's)."""
    cert = df["certified"].to_numpy(bool) if "certified" in df else np.zeros(len(df), bool)
    idx = [int(i) for i in df.loc[cert, "index"]]
    before = before_table(df)
    cb, ca = classify(before, acl_threshold_n), classify(df, acl_threshold_n)
    changed_sol, changed_cls = [], []
    for j in df.index[cert]:
        _, chosen = parse_certify(df.at[j, "attempts"])
        if chosen and chosen != "branch":
            changed_sol.append(int(df.at[j, "index"]))
        if bool(cb.at[j, "injury_prone"]) != bool(ca.at[j, "injury_prone"]) or \
                bool(cb.at[j, "included"]) != bool(ca.at[j, "included"]):
            changed_cls.append(int(df.at[j, "index"]))
    sb = summary(before, acl_threshold_n, confidence)
    nb = numerical_bounds(cb, also_uncertain, confidence)
    ties = [int(i) for i in df.loc[df["certify_tie"].to_numpy(bool), "index"]] if "certify_tie" in df else []
    return {"n_certified": len(idx), "certified_indices": idx,
            "n_certify_other_solution": len(changed_sol), "certify_other_solution_indices": changed_sol,
            "n_certify_class_changed": len(changed_cls), "certify_class_changed_indices": changed_cls,
            "n_certify_ties": len(ties), "certify_tie_indices": ties,
            "certify_before_n_injury_prone": sb["n_injury_prone"], "certify_before_n_included": sb["n_included"],
            "certify_before_fraction": sb["fraction"], "certify_before_ci_low": sb["ci_low"],
            "certify_before_ci_high": sb["ci_high"],
            "certify_before_fraction_numerical_low": nb["fraction_numerical_low"],
            "certify_before_fraction_numerical_high": nb["fraction_numerical_high"],
            "certify_before_numerically_uncertain_indices": nb["numerically_uncertain_indices"]}
