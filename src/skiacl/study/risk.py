"""Which perturbations make a landing injury prone: a risk model over the perturbation ε.

The study's landings differ only in their perturbation at t1 (seven components, deg, POSTURE
order). A logistic regression of the class (injury prone or not) on the standardised components
(z = ε / SD, the SDs of the landings fitted) gives an odds ratio per SD for each component with
its Wald 95 % interval, and a likelihood-ratio test of each component (the model refitted
without it; chi-square with 1 degree of freedom). statsmodels fits it (``Logit``, Newton's
method).

With few landings per component, or one component that nearly decides the class, the classes can
be separated by a combination of the components; the maximum-likelihood estimate then does not
exist (the coefficients run to infinity). Separation is detected by linear programming
(Konis 2007; ``firthmodels.detect_separation``), and every fit is also made with Firth's
penalised likelihood (Firth 1993, Biometrika 80: 27-38; ``firthmodels``), whose estimate is
finite whenever the design has full rank (Kosmidis & Firth 2021, Biometrika 108: 71-82), with
profile penalised-likelihood intervals and penalised likelihood-ratio tests (Heinze & Schemper
2002, Stat. Med. 21: 2409-2419). The maximum-likelihood fit is reported where it exists; under
separation the Firth fit is. Beside a maximum-likelihood fit the Firth one is a small-sample
check: where the two differ much, the maximum-likelihood odds ratios are biased away from 1.

Whether a linear logit misses structure (an interaction such as trunk × hip, a threshold in one
component) is checked by cross-validation: the out-of-fold AUC of the logistic model against that
of gradient-boosted trees (scikit-learn), both on the same stratified folds. A boosting AUC well
above the logistic one says the linear model misses structure; equal AUCs say it does not (on
this many landings).

The model describes this musculoskeletal model under this perturbation distribution. It says
nothing of real skiers while the recording is synthetic.
"""
from __future__ import annotations

import copy
import warnings
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from ..config.schema import section_defaults
from ..config.study import STUDY_SCHEMA_FILE
from ..ocp.settings import POSTURE

__all__ = ["COMPONENTS", "LogisticFit", "standardise", "fit_logistic", "fit_firth", "separation", "cv_auc",
           "probability_map", "partial_dependence", "risk_analysis", "risk_tables"]

COMPONENTS = tuple(f"eps_{p}" for p in POSTURE)
#: ``study.risk`` as config/schema/config.schema.yaml fills it in (folds, Newton iterations, trees).
RISK_DEFAULTS = section_defaults(STUDY_SCHEMA_FILE, "study", "risk")
#: Gradient and step tolerance of the Firth fits. Newton's method converges quadratically, so the
#: coefficients are then exact to far below it and the log likelihood to about its square; 1e-8
#: is too tight on a separated sample, where the penalised likelihood is flat and step halving
#: stalls at rounding level, leaving likelihood-ratio tests uncomputed (seen on the
#: demonstration's first 18 landings: 4 of 7 p-values missing at 1e-8, none at 1e-6).
FIRTH_TOL = 1e-6


def standardise(df: pd.DataFrame, columns: Sequence[str] = COMPONENTS) -> tuple[np.ndarray, np.ndarray]:
    """(z, sd): the columns (deg) divided by their sample SD (ddof 1), not centred (ε = 0 is the
    unperturbed landing and stays z = 0); sd in deg."""
    x = df[list(columns)].to_numpy(float)
    sd = x.std(axis=0, ddof=1)
    if np.any(~np.isfinite(sd)) or np.any(sd <= 0):
        bad = [c for c, s in zip(columns, sd) if not (np.isfinite(s) and s > 0)]
        raise ValueError(f"risk model: components {bad} do not vary over the landings fitted")
    return x / sd, sd


class LogisticFit:
    """A fitted logistic model: intercept then one coefficient per component (per SD)."""

    def __init__(self, names: Sequence[str], params: np.ndarray, cov: np.ndarray, llf: float, n: int,
                 converged: bool):
        self.names, self.params, self.cov = list(names), np.asarray(params, float), np.asarray(cov, float)
        self.llf, self.n, self.converged = float(llf), int(n), bool(converged)

    def linear(self, z: np.ndarray) -> np.ndarray:
        """The linear predictor (logit) at standardised points z (m, k)."""
        return self.params[0] + np.asarray(z, float) @ self.params[1:]

    def probability(self, z: np.ndarray) -> np.ndarray:
        """Predicted probability of injury prone at z (m, k)."""
        return 1.0 / (1.0 + np.exp(-self.linear(z)))


def _logit(y: np.ndarray, z: np.ndarray, maxiter: int):
    """statsmodels' Logit fitted by Newton's method, or None when its Hessian is singular (a
    separated or nearly separated sample, where the probabilities saturate: whether the matrix is
    numerically singular then depends on the last bits of the data, seen on 38 of the
    demonstration's landings in memory but not after a CSV round trip)."""
    import statsmodels.api as sm
    X = sm.add_constant(np.asarray(z, float), has_constant="add")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # convergence / separation warnings: recorded in `converged`
        try:
            return sm.Logit(np.asarray(y, float), X).fit(disp=0, maxiter=maxiter, method="newton")
        except np.linalg.LinAlgError:
            return None


def _num(v: float) -> float | None:
    """A finite float, or None (JSON null) for an infinite or undefined one (separation)."""
    v = float(v)
    return v if np.isfinite(v) else None


def fit_logistic(y: np.ndarray, z: np.ndarray, names: Sequence[str], confidence: float = 0.95, *,
                 maxiter: int = RISK_DEFAULTS["newton_maxiter"]) -> tuple[LogisticFit, list]:
    """Fit logit P(y) = b0 + z b (at most ``maxiter`` Newton iterations). Returns the fit and, per
    component, a dict: name, coef (per SD), se, odds_ratio, or_ci_low, or_ci_high (Wald,
    ``confidence``), lr_chi2 and lr_pvalue (the model without the component, chi-square 1 df;
    None where that fit's Hessian is singular). A singular Hessian of the full fit gives a fit
    that did not converge, with every number None."""
    from scipy import stats
    y, z = np.asarray(y, float), np.asarray(z, float)
    res = _logit(y, z, maxiter)
    k = z.shape[1] + 1
    if res is None:  # singular Hessian: no maximum-likelihood fit (not converged, every number None)
        fit = LogisticFit(names, np.full(k, np.nan), np.full((k, k), np.nan), float("nan"), y.size, False)
    else:
        fit = LogisticFit(names, res.params, res.cov_params(), res.llf, y.size,
                          bool(res.mle_retvals.get("converged", False)))
    q = stats.norm.ppf(0.5 + confidence / 2)
    se = np.sqrt(np.diag(fit.cov))
    rows = []
    for j, name in enumerate(names):
        reduced = _logit(y, np.delete(z, j, axis=1), maxiter) if res is not None else None
        chi2 = max(0.0, 2.0 * (fit.llf - reduced.llf)) if reduced is not None else float("nan")
        b, s = fit.params[j + 1], se[j + 1]
        with np.errstate(over="ignore", invalid="ignore"):
            rows.append({"name": name, "coef": _num(b), "se": _num(s), "odds_ratio": _num(np.exp(b)),
                         "or_ci_low": _num(np.exp(b - q * s)), "or_ci_high": _num(np.exp(b + q * s)),
                         "lr_chi2": _num(chi2), "lr_pvalue": _num(stats.chi2.sf(chi2, 1))})
    return fit, rows


def fit_firth(y: np.ndarray, z: np.ndarray, names: Sequence[str], confidence: float = 0.95, *,
              maxiter: int = RISK_DEFAULTS["newton_maxiter"]) -> tuple[LogisticFit, list]:
    """Fit logit P(y) = b0 + z b by Firth's penalised likelihood (``firthmodels.adapters.statsmodels.
    FirthLogit``, Newton's method, at most ``maxiter`` iterations, gradient and step tolerance
    :data:`FIRTH_TOL`). Returns the fit (its ``cov`` the inverse penalised Fisher information, its ``llf`` the
    penalised log likelihood) and per component the dict of :func:`fit_logistic` with the
    interval from the profile penalised likelihood and the penalised likelihood-ratio test
    (``lr_chi2`` the chi-square, 1 df, of its p-value; both None where the fit without the
    component does not converge), plus ``ci_method``."""
    import statsmodels.api as sm
    from firthmodels.adapters.statsmodels import FirthLogit
    from scipy import stats
    y, z = np.asarray(y, float), np.asarray(z, float)
    X = sm.add_constant(z, has_constant="add")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # non-convergence is recorded in `converged`
        res = FirthLogit(y, X).fit(maxiter=maxiter, pl=True, gtol=FIRTH_TOL, xtol=FIRTH_TOL)
        ci = res.conf_int(alpha=1.0 - confidence, method="pl", maxiter=max(100, maxiter), tol=FIRTH_TOL)
    fit = LogisticFit(names, res.params, res.cov_params(), res.llf, y.size, bool(res.converged))
    rows = []
    for j, name in enumerate(names):
        b, se, p = float(res.params[j + 1]), float(res.bse[j + 1]), float(res.pvalues[j + 1])
        with np.errstate(over="ignore", invalid="ignore"):
            rows.append({"name": name, "coef": _num(b), "se": _num(se), "odds_ratio": _num(np.exp(b)),
                         "or_ci_low": _num(np.exp(ci[j + 1, 0])), "or_ci_high": _num(np.exp(ci[j + 1, 1])),
                         "lr_chi2": _num(stats.chi2.isf(p, 1)) if np.isfinite(p) else None,
                         "lr_pvalue": _num(p), "ci_method": "profile penalised likelihood"})
    return fit, rows


def separation(y: np.ndarray, z: np.ndarray, names: Sequence[str]) -> dict:
    """Whether the classes ``y`` are (quasi-)completely separated by a combination of the columns
    of ``z`` (with an intercept), by the linear program of Konis (2007)
    (``firthmodels.detect_separation``): ``separated`` and, per component, ``"+inf"``, ``"-inf"``
    (the maximum-likelihood coefficient runs to that infinity) or ``"finite"``."""
    from firthmodels import detect_separation
    r = detect_separation(np.asarray(z, float), np.asarray(y, int), fit_intercept=True)
    word = {1: "+inf", -1: "-inf", 0: "finite"}
    return {"separated": bool(r.separation),
            "directions": {n: word[int(d)] for n, d in zip(names, np.asarray(r.directions)[:len(names)])}}


def cv_auc(y: np.ndarray, z: np.ndarray, *, folds: int = RISK_DEFAULTS["folds"], seed: int = 0,
           boosting: Mapping | None = None) -> dict:
    """Out-of-fold AUC of the logistic model and of gradient-boosted trees on the same stratified
    folds (scikit-learn; ``seed`` fixes the folds and the trees; ``boosting``: max_depth,
    learning_rate, max_iter and min_samples_leaf of the trees, default ``study.risk.boosting``).
    Fewer folds when a class has fewer landings than ``folds``; None when a class has fewer than
    2. The trees' AUC is None (with ``boosting_note``) when a training fold has fewer than
    2 x min_samples_leaf landings: no tree can split there, so every prediction would be the
    fold's base rate and the AUC would measure nothing (seen on the demonstration's first 28
    landings: 0.47 from constant trees)."""
    trees = {**RISK_DEFAULTS["boosting"], **(boosting or {})}
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import roc_auc_score
    from sklearn.model_selection import StratifiedKFold
    y = np.asarray(y, int)
    k = int(min(folds, np.bincount(y, minlength=2).min()))
    if k < 2:
        return {"folds": k, "logistic_auc": None, "boosting_auc": None}
    cv = StratifiedKFold(n_splits=k, shuffle=True, random_state=seed)
    splits = list(cv.split(z, y))
    leaf = int(trees["min_samples_leaf"])
    n_train = min(len(tr) for tr, _ in splits)
    grow = n_train >= 2 * leaf
    p_log, p_gb = np.empty(y.size), np.empty(y.size)
    for tr, te in splits:
        lr = LogisticRegression(C=np.inf, max_iter=1000).fit(z[tr], y[tr])  # unpenalised, as the fit
        p_log[te] = lr.predict_proba(z[te])[:, 1]
        if grow:
            gb = HistGradientBoostingClassifier(max_depth=int(trees["max_depth"]),
                                                learning_rate=float(trees["learning_rate"]),
                                                max_iter=int(trees["max_iter"]), min_samples_leaf=leaf,
                                                random_state=seed)
            p_gb[te] = gb.fit(z[tr], y[tr]).predict_proba(z[te])[:, 1]
    out = {"folds": k, "logistic_auc": float(roc_auc_score(y, p_log)),
           "boosting_auc": float(roc_auc_score(y, p_gb)) if grow else None}
    if not grow:
        out["boosting_note"] = (f"not computed: the smallest training fold has {n_train} landings, fewer than two "
                                f"leaves of {leaf} (study.risk.boosting.min_samples_leaf), so no tree could split")
    return out


def probability_map(fit: LogisticFit, i: int, j: int, grid: np.ndarray) -> np.ndarray:
    """Predicted probability on grid x grid (standardised) of components i (rows) and j
    (columns), the other components at 0 (unperturbed)."""
    g = np.asarray(grid, float)
    zi, zj = np.meshgrid(g, g, indexing="ij")
    z = np.zeros((zi.size, len(fit.names)))
    z[:, i], z[:, j] = zi.ravel(), zj.ravel()
    return fit.probability(z).reshape(zi.shape)


def partial_dependence(fit: LogisticFit, i: int, grid: np.ndarray, confidence: float = 0.95) -> tuple:
    """(p, lo, hi): predicted probability along component i (standardised grid), the others at 0,
    with its pointwise interval (delta method on the logit, then mapped to probability)."""
    from scipy import stats
    g = np.asarray(grid, float)
    X = np.zeros((g.size, len(fit.names) + 1))
    X[:, 0], X[:, i + 1] = 1.0, g
    eta = X @ fit.params
    se = np.sqrt(np.einsum("mi,ij,mj->m", X, fit.cov, X))
    q = stats.norm.ppf(0.5 + confidence / 2)
    sig = lambda v: 1.0 / (1.0 + np.exp(-v))  # noqa: E731
    return sig(eta), sig(eta - q * se), sig(eta + q * se)


def _one_fit(df: pd.DataFrame, confidence: float, seed: int, settings: Mapping) -> dict:
    y = df["injury_prone"].to_numpy(bool)
    out: dict = {"n": int(len(df)), "n_injury_prone": int(y.sum())}
    if y.sum() < 2 or (~y).sum() < 2:
        out["status"] = "not fitted: fewer than 2 landings in a class"
        return out
    z, sd = standardise(df)
    maxiter = int(settings["newton_maxiter"])
    fit, rows = fit_logistic(y, z, COMPONENTS, confidence, maxiter=maxiter)
    out["cv"] = cv_auc(y, z, folds=int(settings["folds"]), seed=seed, boosting=settings["boosting"])
    out["separation"] = separation(y, z, COMPONENTS)
    ffit, frows = fit_firth(y, z, COMPONENTS, confidence, maxiter=maxiter)
    for r, s in zip(rows + frows, list(sd) * 2):
        r["sd_deg"] = float(s)
    out["firth"] = _block(ffit, frows) if ffit.converged else {"status": "not converged"}
    sep = out["separation"]["separated"]
    mle = fit.converged and not sep
    why = ("the classes are separated: no maximum-likelihood estimate exists" if sep else
           f"the maximum-likelihood fit did not converge in {maxiter} Newton iterations or its Hessian is singular")
    out["maximum_likelihood"] = _block(fit, rows) if mle else \
        {"status": ("does not exist: the classes are separated by a combination of the components" if sep else
                    f"not converged: {why[len('the maximum-likelihood fit '):]}")}
    if mle:
        out.update({"status": "fitted", "estimator": "maximum likelihood", **_block(fit, rows)})
    elif ffit.converged:
        out.update({"status": "fitted", "estimator": f"Firth ({why})", **_block(ffit, frows)})
    else:
        out["status"] = ("not estimable: neither the maximum-likelihood nor the Firth fit converges within "
                         f"{maxiter} Newton iterations")
    return out


def _block(fit: LogisticFit, rows: list) -> dict:
    """The reported fields of one fit: intercept, log likelihood, components, params, cov and the
    two most influential components (smallest likelihood-ratio p)."""
    order = sorted(range(len(rows)), key=lambda j: (rows[j]["lr_pvalue"] is None, rows[j]["lr_pvalue"] or 0.0))
    return {"intercept": float(fit.params[0]), "log_likelihood": fit.llf, "components": rows,
            "params": [_num(v) for v in fit.params], "cov": [[_num(v) for v in r] for r in fit.cov],
            "most_influential": [COMPONENTS[j] for j in order[:2]]}


def risk_analysis(classification: pd.DataFrame, *, confidence: float = 0.95, seed: int = 0,
                  settings: Mapping | None = None) -> dict:
    """The risk model of one study (its classification table): fitted on every included landing
    (``all``) and without the numerically uncertain ones (``without_uncertain``); ``settings``
    is the config's ``study.risk`` (default its schema defaults)."""
    s = {**RISK_DEFAULTS, **(settings or {})}
    s["boosting"] = {**RISK_DEFAULTS["boosting"], **(s.get("boosting") or {})}
    inc = classification[classification["included"].astype(bool)]
    unc = inc["numerically_uncertain"].astype(bool) if "numerically_uncertain" in inc else \
        pd.Series(False, index=inc.index)
    every = _one_fit(inc, confidence, seed, s)
    # without uncertain landings the second fit is the first (same landings, same folds)
    without = _one_fit(inc[~unc], confidence, seed, s) if unc.any() else copy.deepcopy(every)
    return {"components": list(COMPONENTS), "confidence": float(confidence), "cv_seed": int(seed), "settings": s,
            "n_uncertain": int(unc.sum()), "uncertain_indices": inc.loc[unc, "index"].astype(int).tolist(),
            "all": every, "without_uncertain": without}


#: The two subsets of landings risk.json fits, in the order of its tables.
SUBSETS = ("all", "without_uncertain")


def _or_cols(block: dict, name: str, prefix: str) -> dict:
    """Odds ratio per SD, its interval and the LR p of component ``name`` in one fit block (NaN
    where the fit does not exist)."""
    rows = {r["name"]: r for r in block.get("components", [])}
    r = rows.get(name, {})
    val = lambda k: float("nan") if r.get(k) is None else float(r[k])  # noqa: E731
    return {f"or_{prefix}": val("odds_ratio"), f"or_{prefix}_ci_low": val("or_ci_low"),
            f"or_{prefix}_ci_high": val("or_ci_high"), f"p_{prefix}": val("lr_pvalue")}


def risk_tables(risk: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """risk.json (:func:`risk_analysis`) as two tables: the fits (one row per subset of landings:
    n, injury prone, status, estimator, separated, the cross-validated AUCs) and the odds ratios
    (one row per subset and component: SD in deg, the odds ratio per SD with its interval and LR p
    by maximum likelihood and by Firth, and the reported estimate per degree, OR^(1/SD), for
    comparing variants whose SDs differ)."""
    fits, ors = [], []
    num = lambda v: float("nan") if v is None else float(v)  # noqa: E731
    for sub in SUBSETS:
        b = risk[sub]
        cv = b.get("cv", {})
        sep = b.get("separation", {})
        fits.append({"landings": sub, "n": b["n"], "n_injury_prone": b["n_injury_prone"], "status": b["status"],
                     "estimator": b.get("estimator", ""), "separated": sep.get("separated", ""),
                     "auc_logistic": num(cv.get("logistic_auc")), "auc_boosting": num(cv.get("boosting_auc"))})
        if "components" not in b:
            continue
        ml, fi = b.get("maximum_likelihood", {}), b.get("firth", {})
        for r in b["components"]:
            sd = float(r["sd_deg"])
            row = {"landings": sub, "component": r["name"], "sd_deg": sd, **_or_cols(ml, r["name"], "ml"),
                   **_or_cols(fi, r["name"], "firth"),
                   "or_per_deg_reported": float(r["odds_ratio"]) ** (1.0 / sd) if sd > 0 else float("nan")}
            ors.append(row)
    cols = ["landings", "component", "sd_deg", "or_ml", "or_ml_ci_low", "or_ml_ci_high", "p_ml", "or_firth",
            "or_firth_ci_low", "or_firth_ci_high", "p_firth", "or_per_deg_reported"]
    return pd.DataFrame(fits), pd.DataFrame(ors, columns=cols)
