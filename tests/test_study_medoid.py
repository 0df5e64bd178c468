"""The medoid landing of each group (skiacl.study.medoid) on hand-made landings with known answers."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skiacl.ocp.settings import POSTURE
from skiacl.study.classify import classify
from skiacl.study.medoid import MEDOID_VARIABLES, medoid_landings, medoid_summary, medoid_table, \
    standardised_distances

BASE = {"trunk": 20.0, "hip_r": 40.0, "knee_r": 50.0, "ankle_r": 15.0, "hip_l": 42.0, "knee_l": 52.0,
        "ankle_l": 16.0}


def landings(rows: list[dict]) -> pd.DataFrame:
    """A classified table (threshold 2000 N) from rows with index, status, peak_r, peak_l and
    posture overrides (igc angles, deg; the rest from BASE)."""
    recs = []
    for r in rows:
        rec = {"index": r["index"], "status": r.get("status", "converged"), "peak_acl_r": r["peak_r"],
               "peak_acl_l": r["peak_l"]}
        for p in POSTURE:
            rec[f"igc_{p}"] = r.get(p, BASE[p])
        recs.append(rec)
    return classify(pd.DataFrame(recs), 2000.0)


IP = {"peak_r": 3000.0, "peak_l": 1000.0}  # injury prone, peak on the right
SAFE = {"peak_r": 500.0, "peak_l": 900.0}  # non-injury prone, peak on the left


def test_standardised_distances_by_hand():
    # trunk and knee vary; (10, 50) is the median; L1 is 6 deg off in trunk (SD 21.4), L4 1 deg off in
    # knee (SD 2.77): in SD units L1 is nearer (0.281 < 0.360), in plain degrees L4 would be.
    x = np.array([[10, 56.0], [16, 50.0], [-20, 50.0], [40, 51.0], [10, 49.0]])
    d, med, sd = standardised_distances(x)
    assert med.tolist() == [10.0, 50.0]
    assert sd[0] == pytest.approx(np.sqrt(((x[:, 0] - 11.2) ** 2).sum() / 4))
    assert d[1] == pytest.approx(6 / sd[0]) and d[4] == pytest.approx(1 / sd[1])
    assert d[1] == pytest.approx(0.2806068, abs=1e-6) and d[4] == pytest.approx(0.3603750, abs=1e-6)
    assert int(np.argmin(d)) == 1 and int(np.argmin(np.abs(x - med).sum(axis=1))) == 4
    # a constant column adds nothing; one landing has distance 0; no landing gives NaN statistics
    d2, _, sd2 = standardised_distances(np.column_stack([x, np.full(5, 7.0)]))
    assert sd2[2] == 0.0 and np.allclose(d2, d)
    d1, med1, sd1 = standardised_distances(x[:1])
    assert d1.tolist() == [0.0] and med1.tolist() == [10.0, 56.0] and np.isnan(sd1).all()
    d0, med0, _ = standardised_distances(np.zeros((0, 2)))
    assert d0.size == 0 and np.isnan(med0).all()
    with pytest.raises(ValueError, match="finite"):
        standardised_distances(np.array([[1.0, np.nan]]))


def test_medoid_of_each_group_known_answer():
    rows = [  # injury prone: the same five postures as above, in trunk and knee of the P (right) leg
        {"index": 10, **IP, "trunk": 10, "knee_r": 56},
        {"index": 11, **IP, "trunk": 16, "knee_r": 50},
        {"index": 12, **IP, "trunk": -20, "knee_r": 50},
        {"index": 13, **IP, "trunk": 40, "knee_r": 51},
        {"index": 14, **IP, "trunk": 10, "knee_r": 49},
        # failed, exactly at the injury-prone median: never chosen
        {"index": 15, "status": "failed", **IP, "trunk": 10, "knee_r": 50},
        # no IGC (NaN posture): not a candidate
        {"index": 16, **IP, "trunk": np.nan},
        # non-injury prone with the peak on the LEFT: knee_p is knee_l; median knee_p 60, hip_cl 40
        {"index": 20, **SAFE, "knee_l": 60, "hip_r": 40},
        {"index": 21, **SAFE, "knee_l": 70, "hip_r": 40},
        {"index": 22, **SAFE, "knee_l": 50, "hip_r": 40},
        {"index": 23, **SAFE, "knee_l": 60, "hip_r": 48},  # right hip (CL) off the median
    ]
    df = landings(rows)
    assert medoid_landings(df) == {"injury_prone": 11, "non_injury_prone": 20}
    tab = medoid_table(df)
    assert set(tab["index"]) == {10, 11, 12, 13, 14, 20, 21, 22, 23}
    ip = tab[tab["group"] == "injury_prone"].set_index("index")
    assert ip.loc[11, "distance"] == pytest.approx(0.2806068, abs=1e-6)
    assert ip.loc[14, "distance"] == pytest.approx(0.3603750, abs=1e-6)
    safe = tab[tab["group"] == "non_injury_prone"].set_index("index")
    sd_knee = np.std([60, 70, 50, 60], ddof=1)
    sd_hip = np.std([40, 40, 40, 48], ddof=1)
    # medians: knee_p 60, hip_cl 40 -> 20 at 0, 21 and 22 at 10/sd_knee, 23 at 8/sd_hip
    assert safe.loc[20, "distance"] == pytest.approx(0.0)
    assert safe.loc[21, "distance"] == pytest.approx(10 / sd_knee)
    assert safe.loc[23, "distance"] == pytest.approx(8 / sd_hip)
    assert safe.loc[20, "knee_p"] == 60 and safe.loc[20, "peak_leg"] == "l"
    s = medoid_summary(df)
    assert s["injury_prone"]["index"] == 11 and s["injury_prone"]["n_candidates"] == 5
    assert s["injury_prone"]["median"]["trunk"] == 10.0 and s["injury_prone"]["median"]["knee_p"] == 50.0
    assert s["injury_prone"]["sd"]["hip_p"] == 0.0  # five equal values
    assert s["non_injury_prone"]["posture"]["knee_p"] == 60.0 and s["non_injury_prone"]["peak_leg"] == "l"
    assert s["injury_prone"]["variables"] == list(MEDOID_VARIABLES)


def test_group_of_one_ties_and_empty_group():
    df = landings([{"index": 7, **IP, "trunk": 33},
                   {"index": 3, **SAFE}, {"index": 1, **SAFE}, {"index": 5, **SAFE}])  # identical postures
    assert medoid_landings(df) == {"injury_prone": 7, "non_injury_prone": 1}  # tie: smallest index
    s = medoid_summary(df)
    assert s["injury_prone"]["distance"] == 0.0 and s["injury_prone"]["sd"]["trunk"] is None
    only_safe = landings([{"index": 4, **SAFE}, {"index": 9, **IP, "status": "failed"}])
    assert medoid_landings(only_safe) == {"injury_prone": None, "non_injury_prone": 4}
    assert medoid_summary(only_safe)["injury_prone"]["index"] is None
    with pytest.raises(ValueError, match="unknown posture variable"):
        medoid_landings(df, variables=("trunk", "elbow_p"))
    # the diff variables can be chosen instead of CL
    assert medoid_landings(df, variables=("trunk", "knee_p", "knee_diff"))["non_injury_prone"] == 1


def test_medoid_carries_its_peak_its_mesh_error_and_whether_its_class_could_flip():
    """medoids.json gives each medoid's deciding peak (N) with its mesh error and its
    numerically-uncertain flag, read from the medoid's own row; the Fig. 3c/d caption states them
    (the medoid is one landing: its numerical uncertainty is its own error bar)."""
    from skiacl.figures.captions import caption
    from skiacl.jobs.figures import medoid_caption_numbers
    rows = [{"index": 10, **IP, "trunk": 10}, {"index": 11, **IP, "trunk": 12}, {"index": 12, **IP, "trunk": 30},
            {"index": 20, **SAFE}, {"index": 21, **SAFE, "knee_l": 70}]
    df = landings(rows)
    df["peak_acl_error"] = np.where(df["index"] == 11, 120.0, np.where(df["index"] == 20, 15.0, np.nan))
    df["numerically_uncertain"] = df["index"] == 11
    s = medoid_summary(df)
    ip, safe = s["injury_prone"], s["non_injury_prone"]
    assert ip["index"] == 11 and (ip["peak_acl_max"], ip["peak_acl_error"], ip["numerically_uncertain"]) == \
        (3000.0, 120.0, True)
    assert safe["index"] == 20 and (safe["peak_acl_max"], safe["peak_acl_error"], safe["numerically_uncertain"]) == \
        (900.0, 15.0, False)
    text = caption("medoid_stick_figures", False, **medoid_caption_numbers(s))
    assert "Its deciding peak ACL force: 3000 N ± 120 N (mesh error). It is numerically uncertain" in text
    assert "Its deciding peak ACL force: 900 N ± 15 N (mesh error)." in text and text.count("numerically uncertain") == 1
    bare = medoid_summary(landings(rows))  # no refinement columns: the peak alone
    assert bare["injury_prone"]["peak_acl_error"] is None
    assert "3000 N." in caption("medoid_stick_figures", False, **medoid_caption_numbers(bare))
