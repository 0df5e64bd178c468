"""Figures beyond the paper: the risk model over ε and the paired comparison of variants.

* :func:`fig_risk`: the predicted probability of an injury-prone landing over the two most
  influential perturbation components (the others at 0) with every included landing drawn at
  its own perturbation, coloured by class (numerically uncertain ones apart); beside it one
  partial-dependence curve per component with its pointwise interval.
* :func:`fig_paired`: per sweep variant, each landing's change of its deciding peak ACL force
  against base (N) over base's peak with its numerical error bar, the class changes marked, the
  noise floor's range shaded.

Their captions: :func:`skiacl.figures.captions.risk_caption` and :func:`~skiacl.figures.captions.paired_caption`.
"""
from __future__ import annotations

import os
from typing import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..study.risk import COMPONENTS, LogisticFit, partial_dependence, probability_map
from .captions import component_label, format_or_na
from .kit import LEFT, RIGHT, finish, style

__all__ = ["fit_from_json", "fig_risk", "fig_paired", "UNCERTAIN"]

UNCERTAIN = "#999999"


def fit_from_json(block: Mapping) -> LogisticFit:
    """The LogisticFit stored in a risk.json block (``params``, ``cov``)."""
    return LogisticFit(COMPONENTS, np.asarray(block["params"], dtype=float), np.asarray(block["cov"], dtype=float),
                       block["log_likelihood"], block["n"], block["status"] == "fitted")


def fig_risk(classification: pd.DataFrame, risk: Mapping, *, caption_note: str, out: str | os.PathLike | None = None):
    """The risk figure of one study (``risk`` as written to risk.json)."""
    blk = risk["all"]
    with style():
        fig = Figure(figsize=(10.5, 4.4), constrained_layout=True)
        if blk.get("status") != "fitted":
            ax = fig.add_subplot()
            ax.text(0.5, 0.5, f"risk model not fitted: {blk['status']}", ha="center", va="center")
            ax.set_axis_off()
            return finish(fig, caption_note, out)
        fit = fit_from_json(blk)
        sd = {c["name"]: c["sd_deg"] for c in blk["components"]}
        wo = risk.get("without_uncertain") or {}
        # the numerical uncertainty of the fit: the same model without the numerically uncertain landings
        fit_wo = fit_from_json(wo) if risk.get("n_uncertain") and wo.get("status") == "fitted" else None
        sd_wo = {c["name"]: c["sd_deg"] for c in wo.get("components", [])}
        i, j = (COMPONENTS.index(c) for c in blk["most_influential"])
        gs = fig.add_gridspec(2, 6)
        ax = fig.add_subplot(gs[:, :2])
        g = np.linspace(-3, 3, 121)
        m = probability_map(fit, i, j, g)
        cs = ax.contourf(g * sd[COMPONENTS[j]], g * sd[COMPONENTS[i]], m, levels=np.linspace(0, 1, 11), cmap="RdBu_r",
                         alpha=0.75)
        fig.colorbar(cs, ax=ax, label="P(injury prone), others at 0", shrink=0.8)
        inc = classification[classification["included"].astype(bool)]
        unc = inc["numerically_uncertain"].astype(bool) if "numerically_uncertain" in inc else np.zeros(len(inc), bool)
        ip = inc["injury_prone"].astype(bool)
        for mask, col, lab in ((ip & ~unc, RIGHT, "injury prone"), (~ip & ~unc, LEFT, "not injury prone"),
                               (unc, UNCERTAIN, "numerically uncertain")):
            if mask.any():
                ax.scatter(inc.loc[mask, COMPONENTS[j]], inc.loc[mask, COMPONENTS[i]], s=12, c=col,
                           edgecolors="k", linewidths=0.3, label=lab)
        ax.set_xlabel(f"ε {component_label(COMPONENTS[j])} (deg)")
        ax.set_ylabel(f"ε {component_label(COMPONENTS[i])} (deg)")
        ax.legend(loc="lower left", fontsize=6, frameon=True)
        for k, c in enumerate(COMPONENTS):
            a = fig.add_subplot(gs[k // 4, 2 + k % 4])
            p, lo, hi = partial_dependence(fit, k, g, float(risk["confidence"]))
            x = g * sd[c]
            a.fill_between(x, lo, hi, color=RIGHT, alpha=0.2, lw=0)
            a.plot(x, p, color=RIGHT, lw=1.2)
            if fit_wo is not None:  # its own standardisation: z = eps / its SD
                a.plot(x, partial_dependence(fit_wo, k, x / sd_wo[c], float(risk["confidence"]))[0], color="k",
                       lw=0.8, ls="--")
            row = blk["components"][k]
            a.set_title(f"{component_label(c)}\nOR {format_or_na(row['odds_ratio'])}/SD, "
                        f"p {format_or_na(row['lr_pvalue'], '.2g')}", fontsize=7)
            a.set_ylim(0, 1)
            a.set_xlabel("ε (deg)", fontsize=7)
            if k % 4 == 0:
                a.set_ylabel("P(injury prone)", fontsize=7)
        cv = blk.get("cv") or {}
        a = fig.add_subplot(gs[1, 5])
        a.set_axis_off()
        if cv.get("logistic_auc") is not None:
            a.text(0.0, 0.6, f"cross-validated AUC ({cv['folds']} folds)\nlogistic {cv['logistic_auc']:.2f}\n"
                   f"boosted trees {'n/a' if cv.get('boosting_auc') is None else format(cv['boosting_auc'], '.2f')}",
                   fontsize=7, va="center", transform=a.transAxes)
        if fit_wo is not None:  # the dashed curves' key, off the data
            a.plot([0.0, 0.12], [0.2, 0.2], color="k", lw=0.8, ls="--", transform=a.transAxes)
            a.text(0.15, 0.2, f"without the {risk['n_uncertain']}\nnumerically uncertain", fontsize=6, va="center",
                   transform=a.transAxes)
    return finish(fig, caption_note, out)


def fig_paired(paired: Mapping, base_class: pd.DataFrame, *, caption_note: str, out: str | os.PathLike | None = None):
    """One panel per variant: change of the deciding peak (variant - base, N) per landing against
    base's peak; class changes marked; the noise floor's central 95 % of changes shaded."""
    names = [v for v in paired["variants"] if v != paired.get("noise_floor_variant")] or list(paired["variants"])
    peaks = base_class.set_index("index")["peak_acl_max"]
    thr = float(paired["threshold_base"])
    nf = paired.get("noise_floor_variant")
    band = None
    if nf:
        d = np.array(list(paired["variants"][nf]["peak_difference_per_landing"].values()), float)
        if d.size:
            band = np.percentile(d, [2.5, 97.5])
    with style():
        fig = Figure(figsize=(4.2 * len(names), 3.6), constrained_layout=True)
        for k, v in enumerate(names):
            ax = fig.add_subplot(1, len(names), k + 1)
            r = paired["variants"][v]
            per = r["peak_difference_per_landing"]
            idx = np.array([int(i) for i in per], int)
            x, y = peaks.reindex(idx).to_numpy(float), np.array(list(per.values()), float)
            if band is not None:
                ax.axhspan(band[0], band[1], color="#bbbbbb", alpha=0.5, lw=0, label=f"noise floor ({nf}), 95 %")
            errs = r.get("peak_difference_error_per_landing")
            if errs:  # each difference's numerical error bar (the sum of both mesh error bars)
                e = np.array([np.nan if errs.get(i) is None else errs[i] for i in per], float)
                ok = np.isfinite(e)
                if ok.any():
                    ax.errorbar(x[ok], y[ok], yerr=e[ok], fmt="none", ecolor="#777777", elinewidth=0.5, alpha=0.7,
                                label="numerical error (mesh)")
            ax.scatter(x, y, s=8, c="k", alpha=0.6, lw=0, label="landing")
            up, down = set(r["became_injury_prone"]), set(r["became_non_injury_prone"])
            for sel, col, mk, lab in ((up, RIGHT, "^", "became injury prone"), (down, LEFT, "v", "became not injury prone")):
                msk = np.isin(idx, list(sel))
                if msk.any():
                    ax.scatter(x[msk], y[msk], s=30, c=col, marker=mk, label=lab)
            ax.axvline(thr, color="k", lw=0.6, ls="--")
            ax.axhline(0, color="k", lw=0.6)
            pdiff = r["peak_difference"]
            hl = "" if pdiff.get("hl_shift") is None else (
                f"HL {pdiff['hl_shift']:.0f} N ({pdiff['hl_ci_low']:.0f} to {pdiff['hl_ci_high']:.0f})")
            ax.set_title(f"{v}: {hl}", fontsize=8)
            ax.set_xlabel("base deciding peak ACL force (N)")
            ax.set_ylabel("variant - base (N)")
            ax.legend(fontsize=6, frameon=False, loc="best")
    return finish(fig, caption_note, out)
