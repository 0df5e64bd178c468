"""bench/optimum_spread.py: optima the mesh cannot tell apart, counted by hand on three certified
landings."""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from optimum_spread import spread, summarise  # noqa: E402


def _e(name, j2, peak_r, peak_l=100.0, status="converged"):
    return f"certify_{name}:{status}:J2={j2}:acl={peak_r}/{peak_l}:err=10/10:it=50"


def test_optima_within_the_mesh_error_of_j2_count_and_their_classes_compare():
    rows = [  # landing 0: 1.0 % apart, J2 error 0.004 -> within 0.1 % + 2 x 0.004 / 0.1 = 8.1 %: one optimum, classes differ
        (0, 0.004, [_e("branch", 0.100, 2500.0), _e("reference", 0.101, 1500.0)], False),
        # landing 1: 20 % apart, J2 error 0.001 -> not within 2.1 %: the lowest alone
        (1, 0.001, [_e("branch", 0.050, 2500.0), _e("reference", 0.060, 900.0), _e("adaptive", 0.05, 0, status="failed")],
         False),
        # landing 2: 0.25 % apart with no J2 error: only SAME_J2 (0.1 %) applies, so not within
        (2, 0.0, [_e("branch", 0.0400, 1800.0), _e("reference", 0.0401, 1700.0)], True),
    ]
    df = pd.DataFrame([{"index": i, "certified": True, "included": True, "objective_error": err,
                        "attempts": ";".join(a), "numerically_uncertain": unc} for i, err, a, unc in rows])
    t = spread(df, 2000.0).set_index("index")
    assert t.loc[0, "n_indistinguishable"] == 2 and t.loc[0, "peak_spread_n"] == 1000.0 and t.loc[0, "class_differs"]
    assert t.loc[1, "n_solutions"] == 2 and t.loc[1, "n_indistinguishable"] == 1  # the failed start is no solution
    assert t.loc[2, "n_indistinguishable"] == 1
    s = summarise(t.reset_index())
    assert (s["n_certified_with_two_solutions"], s["n_with_indistinguishable_optima"], s["n_class_differs"]) == (3, 1, 1)
    assert s["class_differs_not_flagged"] == [0] and s["peak_spread_median_n"] == 1000.0
    # landing 0 has no j2err entries (written before they were stored): both tie rules see 1 % > 0.1 %
    assert (s["n_ties_with_mesh_error"], s["n_ties_tolerance_only"]) == (0, 0)


def test_each_starts_own_j2_error_is_used_where_the_attempts_hold_it():
    """0.6 % apart: the reported solution's J2 error (0) would not join them, the starts' own
    (0.0002 each, of J2 0.1: 0.1 % + 0.4 % = 0.5 %) would not either, 0.0003 each (0.7 %) does."""
    def e(name, j2, peak, j2err):
        return f"certify_{name}:converged:J2={j2}:acl={peak}/100:err=10/10:j2err={j2err}:it=50"
    rows = [{"index": i, "certified": True, "included": True, "objective_error": 0.0, "numerically_uncertain": False,
             "attempts": ";".join([e("branch", 0.1, 2500.0, je), e("reference", 0.1006, 1500.0, je)])}
            for i, je in ((0, 0.0002), (1, 0.0003))]
    t = spread(pd.DataFrame(rows), 2000.0).set_index("index")
    assert t.loc[0, "n_indistinguishable"] == 1 and t.loc[1, "n_indistinguishable"] == 2
    # the tie rule on the stored solutions: landing 1's classes differ within both errors, not within 0.1 % alone
    assert t["tie_with_mesh_error"].tolist() == [False, True] and t["tie_tolerance_only"].tolist() == [False, False]
    s = summarise(t.reset_index())
    assert (s["n_ties_with_mesh_error"], s["n_ties_tolerance_only"]) == (1, 0)
    assert abs(t.loc[1, "relative_j2_error"] - 0.003) < 1e-12
