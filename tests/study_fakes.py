"""Small fake solver results (N ~ 10 intervals) for the study tests; no optimal control is run."""
from __future__ import annotations

import numpy as np
import pandas as pd

from skiacl.ocp.analysis import Analysis
from skiacl.ocp.records import LandingResult, SolveRecord
from skiacl.ocp.settings import POSTURE

NX, NU = 82, 16


def fake_result(index: int, n: int = 10, failed: bool = False, t0: float = 0.5, h: float = 0.005,
                seed: int = 0, timing: bool = True) -> LandingResult:
    """A LandingResult with random but index-determined arrays; failed ones carry NaN arrays."""
    rng = np.random.default_rng([seed, index])
    t = t0 + h * np.arange(n + 1)
    eps = rng.normal(0.0, 8.0, len(POSTURE))
    if failed:
        X, U = np.full((NX, n + 1), np.nan), np.full((NU, n), np.nan)
        an = Analysis(np.full((2, n), np.nan), np.full((2, n + 1), np.nan), np.nan,
                      {k: np.nan for k in POSTURE}, np.full(2, np.nan), np.full(2, np.nan))
        rec = SolveRecord("failed", "exception: RuntimeError: boom", -1, np.nan, np.nan, np.nan,
                          float(rng.uniform(1, 2)), {}, t, X, U, an, ["warm_start:Infeasible_Problem_Detected"])
        return LandingResult(index, eps, rec)
    X = rng.normal(size=(NX, n + 1))
    U = rng.uniform(size=(NU, n))
    acl = rng.uniform(0, 3000, size=(2, n))
    bf = rng.uniform(0, 1500, size=(2, n + 1))
    posture = {k: float(rng.normal(40, 15)) for k in POSTURE}
    imax = np.argmax(acl, axis=1)
    td = float(t[2] + 0.001)
    an = Analysis(acl, bf, td, posture, acl[np.arange(2), imax], t[imax] + h / 2 - td)
    status = "acceptable" if index % 5 == 4 else "converged"
    rs = "Solved_To_Acceptable_Level" if status == "acceptable" else "Solve_Succeeded"
    tim = {"function_seconds": float(rng.uniform(1, 5)), "total_seconds": 10.0, "other_seconds": 5.0} if timing else {}
    rec = SolveRecord(status, rs, int(rng.integers(10, 300)), float(rng.uniform(0, 1)), 1e-9, 0.0,
                      float(rng.uniform(10, 20)), tim, t, X, U, an, ["warm_start:" + rs])
    return LandingResult(index, eps, rec)


def fake_refined(index: int, n_fine: int = 17, converged: bool = True, **kw) -> LandingResult:
    """fake_result(index) with a refinement whose last level lies on a finer mesh of ``n_fine``
    intervals over the same horizon (peaks and J2 of that level differ from the study mesh's)."""
    from skiacl.ocp.collocation import Mesh
    from skiacl.ocp.refine import Level, Refinement
    base = fake_result(index, **kw)
    fine = fake_result(index, n=n_fine, h=base.record.t[-1] - base.record.t[0], seed=99, **kw).record
    fine.t = base.record.t[0] + (base.record.t[-1] - base.record.t[0]) * np.arange(n_fine + 1) / n_fine
    a0, a1 = base.record.analysis, fine.analysis
    lv = [Level(0, 0.005, base.record.U.shape[1], "converged", 100, tuple(a0.peak_acl), tuple(a0.peak_time_after_igc),
                base.record.objective, a0.touchdown, 1.0, 1.0),
          Level(1, 0.0025, n_fine, "converged", 40, tuple(a1.peak_acl), tuple(a1.peak_time_after_igc),
                fine.objective, a1.touchdown, 2.0, 2.0)]
    err = tuple(abs(a - b) for a, b in zip(a1.peak_acl, a0.peak_acl))
    base.refinement = Refinement(lv, fine, Mesh(float(fine.t[0]), np.diff(fine.t)), (1, 3), 1, converged, err,
                                 abs(fine.objective - base.record.objective))
    return base


def random_landings(n: int = 200, seed: int = 1, n_failed: int = 7, n_acceptable: int = 11) -> pd.DataFrame:
    """A DataFrame shaped like store.read_landings output, with random peaks and postures."""
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"index": np.arange(n, dtype=np.int64)})
    for p in POSTURE:
        df[f"eps_{p}"] = rng.normal(0, 8, n)
    status = np.array(["converged"] * n, dtype=object)
    perm = rng.permutation(n)
    status[perm[:n_failed]] = "failed"
    status[perm[n_failed:n_failed + n_acceptable]] = "acceptable"
    df["status"] = status
    df["return_status"] = ""
    df["iterations"] = rng.integers(10, 300, n)
    for k in ("objective", "max_violation", "bound_violation"):
        df[k] = rng.uniform(0, 1, n)
    df["touchdown"] = 0.6
    df["peak_acl_r"] = rng.lognormal(7.3, 0.5, n)
    df["peak_acl_l"] = rng.lognormal(7.3, 0.5, n)
    df["peak_time_r"] = rng.uniform(0, 0.1, n)
    df["peak_time_l"] = rng.uniform(0, 0.1, n)
    for p in POSTURE:
        df[f"igc_{p}"] = rng.normal(45 if p != "trunk" else 20, 12, n)
    failed = df["status"] == "failed"
    for k in ("peak_acl_r", "peak_acl_l", "peak_time_r", "peak_time_l", "touchdown") + tuple(f"igc_{p}" for p in POSTURE):
        df.loc[failed, k] = np.nan
    df["wall_seconds"] = rng.uniform(5, 20, n)
    df["attempts"] = ""
    return df
