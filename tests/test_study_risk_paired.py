"""The risk model over ε (skiacl.study.risk) and the paired comparison of variants
(skiacl.study.paired), against data simulated from known models and against statsmodels and
scipy. Every random number comes from a fixed seed (numpy's PCG64 and its normal generator give
the same stream on every CPU), so the data are bit-identical everywhere and only the fits'
rounding differs between BLAS kernels (Newton's method converges to ~1e-8 in the coefficients).
The margins at these seeds dwarf that: the nearest true coefficient lies 0.13 SE (0.007 in the
coefficient) inside its 99 % interval, the weakest null LR p is 0.014 against the bound 1e-3,
the boosted trees' AUC is 0.09 above its bound (0.702 against 0.496 + 0.12) and 0.075 below it
on the linear data."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skiacl.study.paired import (compare_pair, hodges_lehmann, mcnemar_exact, newcombe_paired_ci, paired_table,
                                 signed_rank_cdf, wilcoxon_hl)
from skiacl.study.risk import COMPONENTS, cv_auc, fit_logistic, partial_dependence, probability_map, risk_analysis

BETA = np.array([0.9, -0.6, 0.0, 0.0, 0.4, 0.0, 0.0])  # per SD, the seven components
B0 = -1.0


def simulate(n: int, seed: int, interaction: bool = False):
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, 7))
    eta = (1.5 * z[:, 0] * z[:, 1] - 0.5) if interaction else (B0 + z @ BETA)
    y = rng.random(n) < 1.0 / (1.0 + np.exp(-eta))
    return z, y


@pytest.fixture(scope="module")
def uncertain_study():
    """400 simulated landings (logit -1 + z BETA, SDs of the paper's ε) with every tenth one
    numerically uncertain, and their risk model (seed 2): fitted once for the tests that read it."""
    z, y = simulate(400, 6)
    sd = np.array([9.2, 9.4, 8.7, 5.2, 9.4, 8.7, 5.2])
    df = pd.DataFrame(z * sd, columns=list(COMPONENTS))
    df["index"], df["included"], df["injury_prone"] = np.arange(400), True, y
    df["numerically_uncertain"] = np.arange(400) % 10 == 0
    return df, risk_analysis(df, seed=2)


# ----------------------------------------------------------------------------- risk model
def test_logistic_fit_recovers_known_coefficients_within_their_intervals():
    """Data from logit P = -1 + z BETA (n = 3000): each true coefficient lies in its 99 % Wald
    interval, the likelihood-ratio test finds the three real effects (p < 1e-6) and not the
    four null ones (p > 0.001)."""
    z, y = simulate(3000, 1)
    fit, rows = fit_logistic(y, z, COMPONENTS, confidence=0.99)
    assert fit.converged
    for r, b in zip(rows, BETA):
        assert r["or_ci_low"] <= np.exp(b) <= r["or_ci_high"], r
        assert (r["lr_pvalue"] < 1e-6) if b != 0 else (r["lr_pvalue"] > 1e-3), r
    assert fit.params[0] == pytest.approx(B0, abs=0.15)


def test_lr_statistic_matches_statsmodels_nested_models():
    import statsmodels.api as sm
    z, y = simulate(500, 2)
    fit, rows = fit_logistic(y, z, COMPONENTS)
    full = sm.Logit(y.astype(float), sm.add_constant(z)).fit(disp=0)
    red = sm.Logit(y.astype(float), sm.add_constant(np.delete(z, 0, axis=1))).fit(disp=0)
    assert rows[0]["lr_chi2"] == pytest.approx(2 * (full.llf - red.llf), rel=1e-8)
    assert rows[0]["coef"] == pytest.approx(full.params[1], rel=1e-8)


def test_boosting_sees_an_interaction_the_linear_model_misses():
    """y depends on z_trunk * z_hip only: the boosted trees' out-of-fold AUC is well above the
    logistic model's (which is near 0.5: no main effect); on linear data the trees find nothing
    more (their AUC is not above the logistic model's)."""
    z, y = simulate(1500, 3, interaction=True)
    cv = cv_auc(y, z, seed=1)
    assert cv["boosting_auc"] > cv["logistic_auc"] + 0.12 and cv["logistic_auc"] < 0.6
    z, y = simulate(1500, 4)
    cv = cv_auc(y, z, seed=1)
    assert cv["boosting_auc"] <= cv["logistic_auc"] + 0.02 and cv["logistic_auc"] > 0.7


def test_trees_that_cannot_split_give_no_auc_and_the_default_leaf_is_scikit_learns():
    """On 30 landings in 5 folds each training fold has 24 landings, fewer than two leaves of 20:
    no tree can split, so the trees' AUC is not computed (before, constant trees gave an AUC near
    0.5 that looked like a finding); the logistic AUC still is. With a leaf of 5 the trees grow.
    On 400 landings the default leaf (20) gives exactly scikit-learn's default trees."""
    z, y = simulate(30, 11)
    cv = cv_auc(y, z, seed=1)
    assert cv["boosting_auc"] is None and "24 landings" in cv["boosting_note"] and cv["logistic_auc"] is not None
    small = cv_auc(y, z, seed=1, boosting={"min_samples_leaf": 5})
    assert small["boosting_auc"] is not None and "boosting_note" not in small
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.metrics import roc_auc_score
    from sklearn.model_selection import StratifiedKFold
    z, y = simulate(400, 12)
    p = np.empty(y.size)
    for tr, te in StratifiedKFold(n_splits=5, shuffle=True, random_state=3).split(z, y):
        gb = HistGradientBoostingClassifier(max_depth=3, learning_rate=0.1, max_iter=200, random_state=3)
        p[te] = gb.fit(z[tr], y[tr]).predict_proba(z[te])[:, 1]
    assert cv_auc(y, z, seed=3)["boosting_auc"] == roc_auc_score(y.astype(int), p)


def test_risk_settings_reach_the_fit_and_bad_ones_name_the_key():
    """study.risk's folds and trees are the ones the cross-validation uses: a single boosting
    round of depth 1 (a stump, a step in one component) cannot represent the trunk x hip
    interaction, so its out-of-fold AUC stays at chance (0.496 at these seeds, bound 0.6) where
    the default trees on the same 3 folds see it (0.696, bound 0.6: margins of 0.1 either side,
    far above the BLAS-level rounding of a tree fit). A bad value fails validation, naming the key."""
    from skiacl.config import ConfigError, load_study_config
    z, y = simulate(1500, 3, interaction=True)
    stump = cv_auc(y, z, folds=3, seed=1, boosting={"max_depth": 1, "max_iter": 1})
    assert stump["folds"] == 3 and stump["boosting_auc"] < 0.6
    assert cv_auc(y, z, folds=3, seed=1)["boosting_auc"] > 0.6
    with pytest.raises(ConfigError, match=r"study\.risk\.folds"):
        load_study_config(overrides={"study": {"risk": {"folds": 1}}})


def test_partial_dependence_and_map_follow_the_fit():
    z, y = simulate(1000, 5)
    fit, _ = fit_logistic(y, z, COMPONENTS)
    g = np.linspace(-2, 2, 9)
    p, lo, hi = partial_dependence(fit, 0, g)
    assert np.all(lo <= p) and np.all(p <= hi) and np.all(np.diff(p) > 0)  # trunk raises the risk
    assert p[4] == pytest.approx(1 / (1 + np.exp(-fit.params[0])))  # z = 0: the intercept
    m = probability_map(fit, 0, 1, g)
    assert m[4, 4] == pytest.approx(p[4]) and np.allclose(m[:, 4], p)


def test_risk_analysis_fits_with_and_without_the_uncertain_landings():
    z, y = simulate(400, 6)
    sd = np.array([9.2, 9.4, 8.7, 5.2, 9.4, 8.7, 5.2])
    df = pd.DataFrame(z * sd, columns=list(COMPONENTS))
    df["index"], df["included"], df["injury_prone"] = np.arange(400), True, y
    df["numerically_uncertain"] = np.arange(400) % 10 == 0
    df.loc[3, "included"] = False
    out = risk_analysis(df, seed=2)
    assert out["all"]["n"] == 399 and out["without_uncertain"]["n"] == 399 - 40
    assert out["n_uncertain"] == 40 and out["uncertain_indices"][:2] == [0, 10]
    assert out["all"]["most_influential"] == ["eps_trunk", "eps_hip_r"]
    # standardised by the landings' SDs: the odds ratio is per SD whatever the units
    assert out["all"]["components"][0]["odds_ratio"] == pytest.approx(np.exp(BETA[0]), rel=0.35)


def test_a_separated_sample_is_detected_and_fitted_by_firth():
    """Few landings whose classes a component splits exactly: no maximum-likelihood estimate
    exists, the separation is detected with its direction (trunk's coefficient runs to +inf), and
    the reported fit is Firth's, finite, with the trunk's odds ratio above 1 and its profile
    interval excluding 1 (the penalised LR test rejects no effect; here lower bound 2.0, p 8e-4)."""
    rng = np.random.default_rng(9)
    z = rng.standard_normal((20, 7))
    df = pd.DataFrame(z * 9.0, columns=list(COMPONENTS))
    df["index"], df["included"], df["injury_prone"] = np.arange(20), True, z[:, 0] > 0.3
    risk = risk_analysis(df, seed=1)
    out = risk["all"]
    assert out["separation"]["separated"] is True
    assert out["separation"]["directions"]["eps_trunk"] == "+inf"
    assert out["maximum_likelihood"]["status"].startswith("does not exist")
    assert out["status"] == "fitted" and out["estimator"].startswith("Firth")
    trunk = out["components"][0]
    assert trunk["name"] == "eps_trunk" and all(np.isfinite([trunk["coef"], trunk["or_ci_low"], trunk["or_ci_high"]]))
    assert 1.0 < trunk["or_ci_low"] < trunk["odds_ratio"] < trunk["or_ci_high"]
    assert trunk["lr_pvalue"] < 0.05 and out["most_influential"][0] == "eps_trunk"
    # the figure draws the Firth fit, and its caption says which fit it is and why
    from skiacl.figures.captions import risk_caption
    from skiacl.figures.risk import fig_risk
    risk["synthetic_recording"] = True
    fig = fig_risk(df, risk, caption_note="SYNTHETIC")
    assert len(fig.axes) >= 2  # the map and the curves, not the "not fitted" panel
    text = risk_caption(risk, True)
    assert "Firth" in text and "no maximum-likelihood estimate exists" in text


def test_firth_on_a_two_by_two_table_is_the_haldane_corrected_odds_ratio():
    """Firth's estimate for one binary covariate with an intercept (a saturated model) is the log
    odds ratio of the table with 0.5 added to every cell (Firth 1993), also where a cell is 0 and
    the maximum-likelihood estimate is infinite. Newton's method stops at step 1e-6 and converges
    quadratically: here the estimates are within 1.1e-8 of the formula (the zero cell the
    farthest), inside 1e-7 on every CPU, whose rounding moves them by ~1e-15."""
    from skiacl.study.risk import fit_firth
    for a, b, c, d in ((4, 1, 1, 5), (6, 0, 2, 7), (12, 30, 9, 41)):  # x = 1: a events, b not; x = 0: c, d
        x = np.r_[np.ones(a + b), np.zeros(c + d)][:, None]
        y = np.r_[np.ones(a), np.zeros(b), np.ones(c), np.zeros(d)]
        fit, rows = fit_firth(y, x, ["x"])
        assert fit.converged
        assert rows[0]["coef"] == pytest.approx(np.log((a + 0.5) * (d + 0.5) / ((b + 0.5) * (c + 0.5))), abs=1e-7)
        assert fit.params[0] == pytest.approx(np.log((c + 0.5) / (d + 0.5)), abs=1e-7)
        assert rows[0]["or_ci_low"] < rows[0]["odds_ratio"] < rows[0]["or_ci_high"]


def test_firth_and_maximum_likelihood_agree_on_a_large_sample():
    """Firth's bias correction is O(1/n): on 3000 landings from a known model the two estimates
    differ by less than a tenth of the standard error in every coefficient (here at most 0.07
    SE), the Firth intervals also cover the true coefficients (the nearest lies 0.006 inside, in
    the coefficient, against fits converged to ~1e-8), and the maximum-likelihood fit is the one
    reported."""
    from skiacl.study.risk import fit_firth
    z, y = simulate(3000, 1)
    fit, rows = fit_logistic(y, z, COMPONENTS, confidence=0.99)
    ffit, frows = fit_firth(y, z, COMPONENTS, confidence=0.99)
    for r, f, b in zip(rows, frows, BETA):
        assert abs(r["coef"] - f["coef"]) < 0.1 * r["se"]
        assert f["or_ci_low"] <= np.exp(b) <= f["or_ci_high"], f
    # risk_analysis reports the maximum-likelihood fit where it exists, the Firth one beside it
    # (400 landings: z divided by the landings' SDs, as risk_analysis standardises them)
    z, y = z[:400], y[:400]
    df = pd.DataFrame(z * 9.0, columns=list(COMPONENTS))
    df["index"], df["included"], df["injury_prone"] = np.arange(400), True, y
    out = risk_analysis(df, seed=1)["all"]
    assert out["separation"]["separated"] is False and out["estimator"] == "maximum likelihood"
    zs = z / z.std(axis=0, ddof=1)
    assert out["components"][0]["coef"] == pytest.approx(fit_logistic(y, zs, COMPONENTS)[1][0]["coef"], rel=1e-6)
    assert out["firth"]["components"][0]["coef"] == pytest.approx(fit_firth(y, zs, COMPONENTS)[1][0]["coef"], rel=1e-6)


# ----------------------------------------------------------------------------- paired comparison
def test_mcnemar_matches_statsmodels():
    from statsmodels.stats.contingency_tables import mcnemar
    for a, b, c, d in ((30, 7, 1, 62), (10, 3, 3, 84), (5, 0, 6, 89), (0, 0, 0, 10)):
        ref = mcnemar(np.array([[a, b], [c, d]]), exact=True).pvalue if b + c else 1.0
        assert mcnemar_exact(b, c) == pytest.approx(ref, rel=1e-12)


def test_newcombe_paired_without_correlation_is_the_independent_newcombe_interval():
    """When ad = bc (phi = 0) method 10 reduces to Newcombe's hybrid score interval for two
    independent proportions, which statsmodels implements (method 'newcomb')."""
    from statsmodels.stats.proportion import confint_proportions_2indep
    for a, b, c, d in ((20, 20, 30, 30), (6, 12, 9, 18), (2, 8, 4, 16)):
        assert a * d == b * c
        n = a + b + c + d
        diff, lo, hi = newcombe_paired_ci(a, b, c, d)
        ref = confint_proportions_2indep(a + c, n, a + b, n, method="newcomb", compare="diff")
        assert diff == pytest.approx((c - b) / n)
        assert (lo, hi) == pytest.approx(tuple(ref), abs=1e-12)


def test_newcombe_paired_interval_covers_at_its_level():
    """Coverage of the 95 % interval over 4000 simulated paired studies (n = 200, correlated
    classes, true difference 0.05): within 0.93-0.97 (Newcombe reports near-nominal coverage)."""
    rng = np.random.default_rng(7)
    probs = np.array([0.15, 0.05, 0.10, 0.70])  # both, base only, variant only, neither
    true = probs[2] - probs[1]
    hit = 0
    for _ in range(4000):
        a, b, c, d = rng.multinomial(200, probs)
        _, lo, hi = newcombe_paired_ci(a, b, c, d)
        hit += lo <= true <= hi
    assert 0.93 <= hit / 4000 <= 0.97


def test_signed_rank_distribution_and_hodges_lehmann_agree_with_scipy():
    """The exact null distribution sums to 1 and is symmetric; the Hodges-Lehmann interval's
    ends are where scipy's exact Wilcoxon test of d - shift crosses alpha = 0.05."""
    from scipy.stats import wilcoxon
    cdf = signed_rank_cdf(12)
    pmf = np.diff(np.r_[0.0, cdf])
    assert cdf[-1] == pytest.approx(1.0) and np.allclose(pmf, pmf[::-1])
    d = np.random.default_rng(8).normal(150.0, 300.0, 30)
    hl, lo, hi = hodges_lehmann(d, 0.95)
    assert lo < hl < hi
    tiny = 1e-6
    p = lambda s: wilcoxon(d - s, method="exact").pvalue  # noqa: E731
    assert p(lo - tiny) <= 0.05 < p(lo + tiny)
    assert p(hi + tiny) <= 0.05 < p(hi - tiny)
    i, j = np.triu_indices(30)
    assert hl == pytest.approx(np.median((d[i] + d[j]) / 2))
    w = wilcoxon_hl(d)
    assert w["pvalue"] == pytest.approx(wilcoxon(d).pvalue) and w["hl_shift"] == hl


def test_compare_pair_counts_discordant_landings_each_way():
    base = pd.DataFrame({"index": range(6), "included": [True] * 5 + [False],
                         "injury_prone": [True, True, False, False, False, False],
                         "peak_acl_max": [2500.0, 2100.0, 1900.0, 500.0, 100.0, np.nan]})
    var = base.copy()
    var["injury_prone"] = [True, False, True, False, False, False]
    var["peak_acl_max"] = [2600.0, 1800.0, 2300.0, 600.0, 100.0, np.nan]
    out = compare_pair(base, var)
    assert out["n_paired"] == 5 and out["table"] == {"both": 1, "base_only": 1, "variant_only": 1, "neither": 2}
    assert out["became_injury_prone"] == [2] and out["became_non_injury_prone"] == [1]
    assert out["mcnemar_exact_pvalue"] == 1.0 and out["fraction_difference"] == 0.0
    assert out["peak_difference"]["n"] == 5 and out["peak_difference"]["n_zero"] == 1
    assert paired_table([True, False], [True, True]) == (1, 0, 1, 0)


def test_same_optimum_tells_one_optimum_from_another_by_j2():
    """Base and the noise variant solve one problem: a landing whose J2 agree within SAME_J2
    (relative) reached the same optimum, else another. Counted by hand on six landings, one
    excluded; only the noise-floor variant gets the count."""
    from skiacl.ocp.multistart import SAME_J2
    from skiacl.study.paired import compare_variants, same_optimum
    base = pd.DataFrame({"index": range(6), "included": [True] * 5 + [False],
                         "injury_prone": [True, False, False, False, False, False],
                         "objective": [0.040, 0.030, 0.050, 0.020, 0.010, np.nan],
                         "peak_acl_max": [2500.0, 1500.0, 1900.0, 500.0, 100.0, np.nan]})
    noise = base.copy()
    noise["objective"] = [0.040 * (1 + 0.5 * SAME_J2), 0.027, 0.055, 0.020, 0.010 * (1 - 2 * SAME_J2), np.nan]
    noise["peak_acl_max"] = [2510.0, 1300.0, 2200.0, 500.0, 40.0, np.nan]
    noise["injury_prone"] = [True, False, True, False, False, False]
    o = same_optimum(base, noise)
    assert (o["n"], o["n_same_optimum"], o["n_variant_lower_j2"], o["n_base_lower_j2"]) == (5, 2, 2, 1)
    assert o["same_optimum_includes_mesh_error"] is False
    # with mesh errors of J2: landing 2 (0.050 against 0.055) lies within 0.001 x 0.050 + 0.003 + 0.002
    # of base's, landing 1 (0.030 against 0.027) not within 0.001 x 0.030 + 0.002
    eb, en = base.assign(objective_error=[0.0, 0.002, 0.003, 0.0, 0.0, np.nan]), \
        noise.assign(objective_error=[0.0, 0.0, 0.002, 0.0, np.nan, np.nan])
    oe = same_optimum(eb, en)
    assert oe["same_optimum_includes_mesh_error"] is True
    assert oe["same_optimum_indices"] == [0, 2, 3] and (oe["n_variant_lower_j2"], oe["n_base_lower_j2"]) == (2, 0)
    assert o["same_optimum_indices"] == [0, 3]
    assert o["median_abs_peak_difference_same_optimum"] == pytest.approx(5.0)  # |10|, |0|
    assert o["median_abs_peak_difference_other_optimum"] == pytest.approx(200.0)  # |-200|, |300|, |-60|
    assert o["max_abs_rel_j2_difference"] == pytest.approx(0.1)  # landing 1: 0.027 against 0.030
    other = base.assign(objective=base["objective"] * 2)  # another problem: its J2 are not compared
    out = compare_variants({"base": base, "noise": noise, "other": other}, noise_floor="noise")
    assert out["variants"]["noise"]["same_optimum"] == o and "same_optimum" not in out["variants"]["other"]


# ----------------------------------------------------------------------------- the tables
def test_risk_tables_carry_risk_json_numbers_and_the_per_degree_odds_ratio(uncertain_study):
    """The tables written beside risk.json hold its numbers unchanged: both fits per component, the
    per-degree odds ratio is OR^(1/SD) (a 1-deg change: exp(coef / SD)), and a separated sample
    (no maximum-likelihood estimate) leaves the ml columns empty (NaN), not zero."""
    from skiacl.study.risk import risk_tables
    df, risk = uncertain_study
    fits, ors = risk_tables(risk)
    assert fits["landings"].tolist() == ["all", "without_uncertain"] and fits["n"].tolist() == [400, 360]
    assert fits.loc[0, "auc_logistic"] == risk["all"]["cv"]["logistic_auc"]
    assert len(ors) == 14
    for sub in ("all", "without_uncertain"):
        t = ors[ors["landings"] == sub].reset_index(drop=True)
        for j, (ml, fi) in enumerate(zip(risk[sub]["maximum_likelihood"]["components"],
                                         risk[sub]["firth"]["components"])):
            assert t.loc[j, "component"] == ml["name"] == fi["name"]
            assert (t.loc[j, "or_ml"], t.loc[j, "or_ml_ci_low"], t.loc[j, "p_ml"]) == \
                (ml["odds_ratio"], ml["or_ci_low"], ml["lr_pvalue"])
            assert (t.loc[j, "or_firth"], t.loc[j, "or_firth_ci_high"]) == (fi["odds_ratio"], fi["or_ci_high"])
            assert t.loc[j, "or_per_deg_reported"] == pytest.approx(np.exp(ml["coef"] / ml["sd_deg"]), rel=1e-12)
    rng = np.random.default_rng(9)
    zs = rng.standard_normal((20, 7))
    sep = pd.DataFrame(zs * 9.0, columns=list(COMPONENTS))
    sep["index"], sep["included"], sep["injury_prone"] = np.arange(20), True, zs[:, 0] > 0.3
    fits, ors = risk_tables(risk_analysis(sep, seed=1))
    assert bool(fits.loc[0, "separated"])
    assert ors["or_ml"].isna().all() and ors["or_firth"].notna().all()


def test_paired_summary_counts_as_paired_json_does():
    """One row per variant with paired.json's counts and intervals; the noise-floor variant's row
    gives its same-optimum count, the others whether they are above it."""
    from skiacl.study.paired import compare_variants, paired_summary
    base = pd.DataFrame({"index": range(6), "included": [True] * 5 + [False],
                         "injury_prone": [True, True, False, False, False, False],
                         "objective": [0.04, 0.03, 0.05, 0.02, 0.01, np.nan],
                         "peak_acl_max": [2500.0, 2100.0, 1900.0, 500.0, 100.0, np.nan]})
    noise = base.assign(peak_acl_max=[2510.0, 2050.0, 1950.0, 500.0, 110.0, np.nan])
    var = base.assign(injury_prone=[True, False, True, False, False, False],
                      peak_acl_max=[2600.0, 1800.0, 2300.0, 600.0, 100.0, np.nan])
    out = compare_variants({"base": base, "noise": noise, "var": var}, noise_floor="noise")
    tab = paired_summary(out).set_index("variant")
    assert list(tab.index) == ["noise", "var"]
    v = out["variants"]["var"]
    assert (tab.loc["var", "n_paired"], tab.loc["var", "became_injury_prone"], tab.loc["var", "ceased"]) == (5, 1, 1)
    assert tab.loc["var", "hl_shift_n"] == v["peak_difference"]["hl_shift"]
    assert tab.loc["var", "fraction_difference_ci_low"] == v["fraction_difference_ci_low"]
    assert tab.loc["var", "above_noise_floor"] == str(v["above_noise_floor"]).lower()
    assert tab.loc["noise", "above_noise_floor"] == "(the noise floor)"
    assert tab.loc["noise", "same_optimum"] == "5 of 5" and tab.loc["var", "same_optimum"] == ""
    assert tab.loc["noise", "median_abs_peak_difference_same_optimum_n"] == pytest.approx(10.0)


def test_each_peak_difference_carries_the_sum_of_both_mesh_error_bars():
    """With refinement on, a landing's difference gets the sum of the two runs' error bars (they
    refine on different meshes, so the errors need not cancel); a landing without an error bar in
    either run has none (None, not 0). The figure draws the bars and its caption gives the median."""
    from skiacl.figures.captions import paired_caption
    from skiacl.figures.risk import fig_paired
    from skiacl.study.paired import compare_variants
    base = pd.DataFrame({"index": range(4), "included": [True] * 4, "injury_prone": [True, False, False, False],
                         "peak_acl_max": [2500.0, 1500.0, 1900.0, 500.0], "peak_acl_error": [30.0, 10.0, np.nan, 4.0]})
    var = base.assign(peak_acl_max=[2400.0, 1600.0, 2100.0, 505.0], peak_acl_error=[20.0, -5.0, 7.0, 6.0],
                      injury_prone=[True, False, True, False])
    r = compare_pair(base, var)
    assert r["peak_difference_error_per_landing"] == {0: 50.0, 1: 15.0, 2: None, 3: 10.0}
    assert r["median_peak_difference_error"] == 15.0
    # |d| = 100, 100, 200, 5 against 50, 15, none, 10: two beyond their bar, of the three with one
    assert (r["n_beyond_numerical_error"], r["n_with_numerical_error"]) == (2, 3)
    assert "peak_difference_error_per_landing" not in compare_pair(base.drop(columns="peak_acl_error"), var)
    out = compare_variants({"base": base, "var": var})
    out.update(threshold_base=2000.0)
    fig = fig_paired(out, base, caption_note="SYNTHETIC")
    ax = fig.axes[0]
    assert "numerical error (mesh)" in ax.get_legend_handles_labels()[1]
    assert "median var 15 N" in paired_caption(out, True)


def test_the_risk_figure_draws_the_fit_without_the_uncertain_landings(uncertain_study):
    """Both uncertainties in fig_risk: the band of each curve is the sampling interval, the dashed
    line the same model fitted without the numerically uncertain landings, evaluated at the same
    ε in degrees (each fit standardised by its own SDs)."""
    from skiacl.figures.captions import risk_caption
    from skiacl.figures.risk import fig_risk, fit_from_json
    df, risk = uncertain_study
    fig = fig_risk(df, risk, caption_note="SYNTHETIC")
    trunk = next(a for a in fig.axes if a.get_title().startswith("trunk"))
    dashed = [ln for ln in trunk.get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == 1
    x, p = dashed[0].get_data()
    wo = risk["without_uncertain"]
    want = fit_from_json(wo).params
    sd0 = wo["components"][0]["sd_deg"]
    assert np.allclose(p, 1 / (1 + np.exp(-(want[0] + want[1] * x / sd0))), rtol=1e-12)
    assert "Dashed: the same model fitted without the 40 numerically uncertain" in risk_caption(risk, True)
    none = risk_analysis(df.assign(numerically_uncertain=False), seed=2)
    trunk = next(a for a in fig_risk(df, none, caption_note="").axes if a.get_title().startswith("trunk"))
    assert not [ln for ln in trunk.get_lines() if ln.get_linestyle() == "--"]


def test_a_singular_hessian_is_a_failed_fit_not_a_crash(monkeypatch):
    """statsmodels raises LinAlgError when the Hessian of a (nearly) separated sample is singular;
    whether it is depends on the data's last bits (seen on 38 demonstration landings in memory, not
    after a CSV round trip), so the risk model must not crash on it: a singular full fit is a
    maximum-likelihood fit that did not converge (Firth's is reported), a singular reduced fit
    leaves that component's LR test None. Forced here by making statsmodels raise."""
    import statsmodels.discrete.discrete_model as dm
    z, y = simulate(300, 8)
    df = pd.DataFrame(z * 9.0, columns=list(COMPONENTS))
    df["index"], df["included"], df["injury_prone"] = np.arange(300), True, y
    orig = dm.Logit.fit

    def singular_when(ncols):
        def fit(self, *a, **k):
            if self.exog.shape[1] == ncols:
                raise np.linalg.LinAlgError("Singular matrix")
            return orig(self, *a, **k)
        return fit

    monkeypatch.setattr(dm.Logit, "fit", singular_when(8))  # the full model (intercept + 7)
    out = risk_analysis(df, seed=1)["all"]
    assert out["status"] == "fitted" and out["estimator"].startswith("Firth (the maximum-likelihood fit did not")
    assert out["maximum_likelihood"]["status"].startswith("not converged: did not converge")
    monkeypatch.setattr(dm.Logit, "fit", singular_when(7))  # every reduced model
    fit, rows = fit_logistic(y.astype(float), z, COMPONENTS)
    assert fit.converged and all(r["lr_pvalue"] is None and r["odds_ratio"] is not None for r in rows)
