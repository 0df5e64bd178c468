"""bench/compare_classifications.py: two studies' classes compared landing by landing, counted by
hand on four landings."""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from compare_classifications import compare  # noqa: E402


def _table(rows):
    cols = ["index", "status", "peak_acl_max", "peak_acl_error", "injury_prone", "certified", "objective",
            "included", "numerically_uncertain", "error_bar"]
    return pd.DataFrame([dict(zip(cols, r)) for r in rows]).set_index("index")


def test_classes_are_compared_on_the_landings_both_include():
    old = _table([(0, "converged", 2500.0, 50.0, True, True, 0.03, True, False, "measured"),
                  (1, "converged", 900.0, 200.0, False, False, 0.04, True, False, "envelope_level1"),
                  (2, "failed", float("nan"), float("nan"), False, True, 0.4, False, True, "none"),
                  (3, "converged", 1500.0, 30.0, False, True, 0.05, True, False, "measured")])
    new = _table([(0, "converged", 1800.0, 40.0, False, True, 0.031, True, False, "measured"),
                  (1, "converged", 950.0, 210.0, False, False, 0.04, True, False, "envelope_level1"),
                  (2, "converged", 2100.0, 20.0, True, True, 0.05, True, False, "measured"),
                  (3, "converged", 1400.0, 30.0, False, True, 0.05, True, False, "measured")])
    out = compare(old, new)
    # landing 2 is included on one side only; of 0, 1, 3 landing 0 changes (prone -> not)
    assert out["n_common"] == 4 and out["n_both_included"] == 3 and out["n_same_class"] == 2
    assert [c["index"] for c in out["changed"]] == [0] and out["changed"][0]["old_prone"] is True
    assert out["old"]["n_injury_prone"] == 1 and out["old"]["n_included"] == 3 and out["old"]["n_failed"] == 1
    assert out["new"]["n_injury_prone"] == 1 and out["new"]["n_included"] == 4
    assert "j2_new_over_old" not in out["landings"][0]  # other references: J2 not compared
    same = compare(old, new, same_problem=True)
    assert abs(same["landings"][0]["j2_new_over_old"] - 0.031 / 0.03) < 1e-12
