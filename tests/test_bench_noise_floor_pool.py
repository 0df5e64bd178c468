"""bench/noise_floor_pool.py: pooling two runs' certified solutions of one problem, counted by
hand on two landings."""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from noise_floor_pool import pool, summarise  # noqa: E402


def _e(name, j2, peak, status="converged"):
    return f"certify_{name}:{status}:J2={j2}:acl={peak}/100:err=10/10:it=50"


def _run(rows):
    return pd.DataFrame([{"index": i, "included": True, "certified": True, "objective": j2, "peak_acl_max": p,
                          "injury_prone": p > 2000.0, "attempts": ";".join(a)} for i, j2, p, a in rows]).set_index("index")


def test_the_pool_is_the_lowest_j2_of_both_runs():
    base = _run([(0, 0.040, 2500.0, [_e("branch", 0.040, 2500.0), _e("reference", 0.045, 1500.0)]),
                 (1, 0.030, 1200.0, [_e("branch", 0.030, 1200.0), _e("adaptive", 0.050, 900.0, "failed")])])
    noise = _run([(0, 0.035, 1800.0, [_e("branch", 0.035, 1800.0), _e("adaptive", 0.036, 2600.0)]),
                  (1, 0.030, 1210.0, [_e("branch", 0.030, 1210.0)])])
    m = pool(base, noise, 2000.0).set_index("index")
    assert m.loc[0, "pool_j2"] == 0.035 and m.loc[0, "pool_from"] == "noise:branch" and not m.loc[0, "pool_injury_prone"]
    assert m.loc[1, "n_solutions"] == 2  # both branches; the failed start is no candidate
    s = summarise(m.reset_index())
    assert s["base"]["reports_pool_lowest_j2"] == 1 and s["noise"]["reports_pool_lowest_j2"] == 2
    assert s["base"]["class_is_pools"] == 1 and s["noise"]["class_is_pools"] == 2
    assert s["j2_spread_max"] == 0.045 / 0.035 - 1.0
