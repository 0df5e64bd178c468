"""The medoid landing of each group: the solved landing whose posture at initial ground contact
(IGC) is nearest the group's median posture (the landings drawn in Fig. 3c/d).

The paper draws "the skier at the median values of each group". Medians taken angle by angle do
not form a posture the model can reach at IGC (the chain of medians does not close onto the snow),
so we draw a real landing instead: the group's *medoid*, chosen as follows.

- Posture vector (deg, paper convention): the seven variables of Fig. 3a/b and Table 1,
  :data:`MEDOID_VARIABLES` = ``trunk, hip_p, knee_p, ankle_p, hip_cl, knee_cl, ankle_cl`` (leg with
  the peak ACL force P and contralateral leg CL). The ``*_diff`` variables (P - CL) are linear
  combinations of these and would count the same information twice, so they are left out.
- Candidates: the group's included landings (converged or acceptable; failed solves never) whose
  seven variables are all finite (a landing without IGC has none).
- Units: each variable is divided by its sample standard deviation (``ddof = 1``) within the group,
  so a degree of trunk lean and a degree of knee flexion count by how much they vary in the group.
  A variable whose SD is zero (every candidate equal) or undefined (a group of one) adds nothing.
- Distance: Euclidean, ``d_i = sqrt(sum_v ((x_iv - median_v) / sd_v)^2)`` (dimensionless, in SDs),
  with ``median_v`` the group's median of variable v over the candidates.
- The medoid is the candidate with the smallest distance; an exact tie goes to the smallest
  landing index. An empty group has no medoid (``None``).

Everything here is pure (pandas/numpy in, plain values out) and cheap.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from .stats import GROUPS, posture_variables

__all__ = ["MEDOID_VARIABLES", "standardised_distances", "medoid_table", "medoid_landings", "medoid_summary"]

MEDOID_VARIABLES = ("trunk", "hip_p", "knee_p", "ankle_p", "hip_cl", "knee_cl", "ankle_cl")


def standardised_distances(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances of each row of ``values`` (n, v) (deg) from the column medians, in SD units.

    Returns ``(distance (n,), median (v,), sd (v,))``: medians and sample SDs (``ddof = 1``, deg)
    per column; a column whose SD is zero or undefined (n = 1) contributes nothing to the
    distance. ``values`` must be finite; n = 0 gives empty distances and NaN medians and SDs."""
    x = np.asarray(values, dtype=float)
    if x.ndim != 2:
        raise ValueError(f"values must be a 2-D array (landings x variables), got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("values must be finite (drop landings without a posture at IGC first)")
    n, v = x.shape
    if n == 0:
        return np.zeros(0), np.full(v, np.nan), np.full(v, np.nan)
    med = np.median(x, axis=0)
    sd = np.std(x, axis=0, ddof=1) if n > 1 else np.full(v, np.nan)
    use = np.isfinite(sd) & (sd > 0)
    z = np.zeros_like(x)
    z[:, use] = (x[:, use] - med[use]) / sd[use]
    return np.sqrt(np.sum(z * z, axis=1)), med, sd


def medoid_table(classification: pd.DataFrame, variables: Sequence[str] = MEDOID_VARIABLES) -> pd.DataFrame:
    """Every candidate landing with its group and distance: columns ``index``, ``group``
    (``injury_prone`` / ``non_injury_prone``), ``distance`` (SD units), ``is_medoid`` (bool),
    ``peak_leg`` and the ``variables`` (deg), sorted by group (in :data:`~skiacl.study.stats.GROUPS`
    order), distance and index. ``classification`` is a classified landing table
    (:func:`skiacl.study.classify.classify`, or ``classification.csv`` read back)."""
    variables = list(variables)
    pv = posture_variables(classification)
    unknown = [v for v in variables if v not in pv]
    if unknown:
        raise ValueError(f"unknown posture variable(s) {unknown}; known: {[c for c in pv if c not in ('index',)]}")
    ok = pv["included"].astype(bool) & np.isfinite(pv[variables].to_numpy(float)).all(axis=1)
    pv = pv[ok]
    frames = []
    for g in GROUPS:
        d = pv[pv["injury_prone"].astype(bool) == (g == "injury_prone")]
        dist, _, _ = standardised_distances(d[variables].to_numpy(float))
        frame = pd.DataFrame({"index": d["index"].to_numpy(np.int64), "group": g, "distance": dist,
                              "peak_leg": d["peak_leg"].to_numpy(object)})
        for v in variables:
            frame[v] = d[v].to_numpy(float)
        frame = frame.sort_values(["distance", "index"], kind="mergesort").reset_index(drop=True)
        frame["is_medoid"] = np.arange(len(frame)) == 0
        frames.append(frame)
    cols = ["index", "group", "distance", "is_medoid", "peak_leg", *variables]
    return pd.concat(frames, ignore_index=True)[cols] if frames else pd.DataFrame(columns=cols)


def medoid_landings(classification: pd.DataFrame,
                    variables: Sequence[str] = MEDOID_VARIABLES) -> dict[str, int | None]:
    """``{"injury_prone": index, "non_injury_prone": index}``: the global landing index of each
    group's medoid (module docstring), ``None`` for a group without candidates."""
    tab = medoid_table(classification, variables)
    out: dict[str, int | None] = {}
    for g in GROUPS:
        rows = tab[(tab["group"] == g) & tab["is_medoid"]]
        out[g] = int(rows["index"].iloc[0]) if len(rows) else None
    return out


def medoid_summary(classification: pd.DataFrame,
                   variables: Sequence[str] = MEDOID_VARIABLES) -> dict[str, dict]:
    """Per group: ``index`` (the medoid's, or None), ``distance`` (SD units), ``n_candidates``,
    ``peak_leg``, ``posture`` (the medoid's variables, deg), ``median`` and ``sd`` (the group's,
    deg; None where undefined), ``variables``, and the medoid's deciding peak ACL force
    ``peak_acl_max`` (N) with its mesh error ``peak_acl_error`` (N; None without refinement) and
    ``numerically_uncertain`` (whether its class could flip; None where the table has no flag).
    The content of ``results/<variant>/medoids.json``."""
    variables = list(variables)
    tab = medoid_table(classification, variables)

    def num(v) -> float | None:
        return float(v) if v is not None and np.isfinite(v) else None

    out: dict[str, dict] = {}
    for g in GROUPS:
        d = tab[tab["group"] == g]
        _, med, sd = standardised_distances(d[variables].to_numpy(float))
        entry: dict = {"n_candidates": int(len(d)), "variables": variables,
                       "median": {v: num(m) for v, m in zip(variables, med)},
                       "sd": {v: num(s) for v, s in zip(variables, sd)},
                       "index": None, "distance": None, "peak_leg": None, "posture": None,
                       "peak_acl_max": None, "peak_acl_error": None, "numerically_uncertain": None}
        if len(d):
            m = d[d["is_medoid"]].iloc[0]
            row = classification[classification["index"].astype(int) == int(m["index"])].iloc[0]
            entry.update(index=int(m["index"]), distance=float(m["distance"]), peak_leg=str(m["peak_leg"]),
                         posture={v: float(m[v]) for v in variables},
                         peak_acl_max=num(row["peak_acl_max"]) if "peak_acl_max" in row else None,
                         peak_acl_error=num(row["peak_acl_error"]) if "peak_acl_error" in row else None,
                         numerically_uncertain=(bool(row["numerically_uncertain"])
                                                if "numerically_uncertain" in row else None))
        out[g] = entry
    return out

