"""Classification at the threshold and study counts with a Clopper-Pearson interval."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import beta, binomtest

from skiacl.study.classify import classify, summary, sweep_table
from study_fakes import random_landings


def small() -> pd.DataFrame:
    return pd.DataFrame({
        "index": np.arange(7),
        "status": ["converged", "converged", "acceptable", "failed", "converged", "failed", "acceptable"],
        "peak_acl_r": [2500.0, 1000.0, 2000.0, np.nan, 1999.0, np.nan, 3000.0],
        "peak_acl_l": [1000.0, 2100.0, 1500.0, np.nan, 1999.0, 5000.0, 3000.0],
    })


def test_classify_by_hand():
    c = classify(small(), acl_threshold_n=2000.0)
    assert c["included"].tolist() == [True, True, True, False, True, False, True]
    np.testing.assert_array_equal(c["peak_acl_max"], [2500, 2100, 2000, np.nan, 1999, np.nan, 3000])
    assert c["peak_leg"].tolist() == ["r", "l", "r", None, "r", None, "r"]
    # 2000 N exactly does not exceed the threshold; a failed landing's 5000 N is not counted
    assert c["injury_prone"].tolist() == [True, True, False, False, False, False, True]
    assert c["injury_prone"].dtype == bool and c["included"].dtype == bool
    assert "injury_prone" not in small()  # input untouched
    assert classify(small(), acl_threshold_n=1990.0)["injury_prone"].tolist() == [True, True, True, False, True, False, True]


def test_summary_by_hand_and_scipy():
    s = summary(small(), acl_threshold_n=2000.0)
    assert (s["n_total"], s["n_converged"], s["n_acceptable"], s["n_failed"], s["n_included"],
            s["n_injury_prone"], s["n_injury_prone_r"], s["n_injury_prone_l"]) == (7, 3, 2, 2, 5, 3, 2, 1)
    assert s["fraction"] == pytest.approx(3 / 5)
    ci = binomtest(3, 5).proportion_ci(0.95, method="exact")
    assert (s["ci_low"], s["ci_high"]) == (ci.low, ci.high)
    # Clopper-Pearson from the beta distribution, independently
    assert s["ci_low"] == pytest.approx(beta.ppf(0.025, 3, 3), rel=1e-9)
    assert s["ci_high"] == pytest.approx(beta.ppf(0.975, 4, 2), rel=1e-9)
    s90 = summary(small(), 2000.0, confidence=0.9)
    assert s90["ci_high"] - s90["ci_low"] < s["ci_high"] - s["ci_low"]


def test_summary_random_frame():
    df = random_landings(300, seed=4)
    s = summary(df, acl_threshold_n=2200.0)
    ok = df["status"].isin(["converged", "acceptable"])
    k = int((np.maximum(df["peak_acl_r"], df["peak_acl_l"])[ok] > 2200.0).sum())
    assert s["n_included"] == ok.sum() == 300 - 7 and s["n_injury_prone"] == k
    assert s["n_injury_prone_r"] + s["n_injury_prone_l"] == k
    ci = binomtest(k, int(ok.sum())).proportion_ci(0.95, method="exact")
    assert (s["ci_low"], s["ci_high"]) == pytest.approx((ci.low, ci.high))


def test_degenerate_and_errors():
    all_failed = small().assign(status="failed")
    s = summary(all_failed)
    assert s["n_included"] == 0 and np.isnan(s["fraction"]) and np.isnan(s["ci_low"])
    s0 = summary(small(), acl_threshold_n=1e9)
    assert s0["n_injury_prone"] == 0 and s0["ci_low"] == 0.0 and s0["ci_high"] > 0
    bad = small()
    bad.loc[0, "peak_acl_r"] = np.nan
    with pytest.raises(ValueError, match=r"\[0\]"):
        classify(bad)
    with pytest.raises(ValueError):
        summary(small(), confidence=1.5)


def test_sweep_table():
    t = sweep_table({"baseline": summary(small()), "threshold 1990 N": summary(small(), 1990.0)})
    assert t["variant"].tolist() == ["baseline", "threshold 1990 N"]
    assert t["n_injury_prone"].tolist() == [3, 5]


def test_classification_table_round_trips_and_bad_tables_name_file_column_and_row(tmp_path):
    """read_classification gives back the flags as booleans and the numbers exactly; a table missing
    a column, or with a flag that is not True/False, is refused naming the file, the column and the
    row (before, a missing column was a bare KeyError and a flag 'yes' or an empty cell read as True)."""
    from skiacl.jobs.analysis import read_classification
    df = pd.DataFrame({"index": [0, 1, 2], "status": ["converged", "failed", "converged"],
                       "return_status": ["Solve_Succeeded", "Maximum_Iterations_Exceeded", "Solve_Succeeded"],
                       "attempts": ["warm_start:Solve_Succeeded", "", "warm_start:Solve_Succeeded"],
                       "included": [True, False, True], "injury_prone": [True, False, False],
                       "numerically_uncertain": [False, False, True],
                       "peak_acl_max": [2345.678901234567, np.nan, 1000.1], "peak_leg": ["r", None, "l"]})
    p = tmp_path / "classification.csv"
    df.to_csv(p, index=False)
    back = read_classification(p)
    assert back["included"].dtype == bool and back["numerically_uncertain"].tolist() == [False, False, True]
    assert back.loc[0, "peak_acl_max"] == 2345.678901234567 and back["peak_leg"].tolist() == ["r", None, "l"]
    df.drop(columns="peak_leg").to_csv(p, index=False)
    with pytest.raises(ValueError, match=r"classification.csv: not a classification table: missing column\(s\) peak_leg"):
        read_classification(p)
    bad = df.astype({"numerically_uncertain": object})
    bad.loc[2, "numerically_uncertain"] = "yes"
    bad.to_csv(p, index=False)
    with pytest.raises(ValueError, match=r"classification.csv: column numerically_uncertain, row 3: 'yes' is not True or False"):
        read_classification(p)
    bad.loc[2, "numerically_uncertain"] = None
    bad.to_csv(p, index=False)
    with pytest.raises(ValueError, match=r"column numerically_uncertain, row 3: nan is not True or False"):
        read_classification(p)
