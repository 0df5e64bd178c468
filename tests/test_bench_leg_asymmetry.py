"""bench/leg_asymmetry.py: the risk model one knee at a time, on simulated landings whose truth is
known (each knee driven by its own leg's knee component; symmetric or not).

Why the bounds hold on any machine: the landings come from a seeded numpy generator (the same
numbers everywhere), and every fit is a logistic or Firth likelihood, which is concave with one
optimum, so machines differ only by rounding (far below 1e-6); the margins seen are 0.4 in the
odds ratio (true 4.48, interval 2.99-4.88 right, 3.52-6.10 left), 0.26 and 0.84 in the log odds
ratio difference against 0 (symmetric -0.44 to +0.26; asymmetric +0.84 to +1.79)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from leg_asymmetry import leg_asymmetry, mirror_bootstrap  # noqa: E402

from skiacl.study.risk import COMPONENTS  # noqa: E402


def _landings(n: int, beta_r: float, beta_l: float, seed: int) -> pd.DataFrame:
    """Peaks (N) whose exceedance of 2000 N is logistic in the own leg's knee component (per SD):
    right knee slope ``beta_r``, left ``beta_l``, the same baseline."""
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, 7))
    df = pd.DataFrame(z * 8.0, columns=list(COMPONENTS))
    for side, j, b in (("r", COMPONENTS.index("eps_knee_r"), beta_r), ("l", COMPONENTS.index("eps_knee_l"), beta_l)):
        latent = -0.5 + b * z[:, j] + rng.logistic(size=n)  # logistic noise: exactly a logit model
        df[f"peak_acl_{side}"] = 2000.0 + 400.0 * latent
    df["index"], df["included"] = np.arange(n), True
    df["peak_acl_max"] = df[["peak_acl_r", "peak_acl_l"]].max(axis=1)
    df["peak_leg"] = np.where(df["peak_acl_r"] >= df["peak_acl_l"], "r", "l")
    df["injury_prone"] = df["peak_acl_max"] > 2000.0
    return df


def test_counts_and_each_knees_own_component_by_hand():
    df = _landings(600, 1.5, 1.5, seed=3)
    out = leg_asymmetry(df, 2000.0)
    r, l = df["peak_acl_r"] > 2000.0, df["peak_acl_l"] > 2000.0
    assert out["knees"]["right"]["n_above"] == int(r.sum()) and out["n_both_above"] == int((r & l).sum())
    assert out["deciding_knee_of_injury_prone"] == {"right": int((df["injury_prone"] & (df["peak_leg"] == "r")).sum()),
                                                    "left": int((df["injury_prone"] & (df["peak_leg"] == "l")).sum())}
    fr = {c["name"]: c for c in out["knees"]["right"]["fit"]["firth"]["components"]}
    fl = {c["name"]: c for c in out["knees"]["left"]["fit"]["firth"]["components"]}
    # the true odds ratio per SD, exp(1.5) = 4.5, lies in each knee's own interval; the other knee's does not matter
    assert fr["eps_knee_r"]["or_ci_low"] < np.exp(1.5) < fr["eps_knee_r"]["or_ci_high"]
    assert fl["eps_knee_l"]["or_ci_low"] < np.exp(1.5) < fl["eps_knee_l"]["or_ci_high"]
    assert fr["eps_knee_l"]["lr_pvalue"] > 0.001 and fl["eps_knee_r"]["lr_pvalue"] > 0.001


def test_the_mirror_bootstrap_tells_an_asymmetry_from_none():
    """Symmetric truth: the interval of the knee pair's log OR difference holds 0; right knee twice
    as sensitive (log OR 2.0 against 0.7): the interval lies above 0. 200 resamples, seeded."""
    sym = mirror_bootstrap(_landings(600, 1.2, 1.2, seed=4), 2000.0, n_boot=200, seed=2)["pairs"]["eps_knee_r"]
    lo, hi = sym["log_or_difference_ci95"]
    assert lo < 0.0 < hi
    asym = mirror_bootstrap(_landings(600, 2.0, 0.7, seed=5), 2000.0, n_boot=200, seed=2)["pairs"]["eps_knee_r"]
    assert asym["log_or_difference_ci95"][0] > 0.0 and asym["fraction_right_stronger"] == 1.0
