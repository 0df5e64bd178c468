"""Rules of ``workflow/rules/risk.smk``: the risk model over ε of each variant (``risk_model``)
and the paired comparison of the sweep's variants with base (``compare_variants``)."""
from __future__ import annotations

import os
from typing import Mapping, Sequence

from ..figures.captions import SYNTHETIC, paired_caption, risk_caption
from ..figures.risk import fig_paired, fig_risk
from ..fileio import write_text_atomic
from ..study.paired import compare_variants, paired_summary
from ..study.risk import risk_analysis, risk_tables
from ..study.stats import to_markdown
from .analysis import read_classification
from .environment import Log, stamp, write_json
from .figures import figure_context, save_outputs
from .progress import beyond_error_line, same_optimum_line
from .provenance import result_provenance

__all__ = ["run_risk_model", "run_compare_variants"]


def _synthetic_line(synthetic: bool) -> str:
    """The Markdown tables' first line: the captions' SYNTHETIC disclaimer, in bold."""
    return f"**{SYNTHETIC.strip()}**\n\n" if synthetic else ""


def run_risk_model(classification_csv, recording_json, out_json, out_pdf, caption_txt, *, confidence: float,
                   seed: int, settings: Mapping | None = None, dpi: int = 150, log: Log = stamp,
                   out_csv=None, out_md=None, summary_json=None) -> dict:
    """Fit the risk model (:func:`skiacl.study.risk.risk_analysis`, cross-validation folds from
    ``seed``; ``settings``: the config's ``study.risk``) to one variant's classification; write
    risk.json, its figure with caption and, when given, the odds-ratio table (``out_csv``) and both
    tables, fits and odds ratios, as Markdown (``out_md``). risk.json's ``provenance`` names the
    classification and, given, the variant's ``summary_json`` (whose provenance goes back to the
    solves)."""
    df = read_classification(classification_csv)
    synthetic, note = figure_context(recording_json)
    risk = risk_analysis(df, confidence=float(confidence), seed=int(seed), settings=settings)
    risk["synthetic_recording"] = synthetic
    src = {"classification": classification_csv, **({"summary": summary_json} if summary_json is not None else {})}
    risk["provenance"] = result_provenance({"confidence": float(confidence), "seed": int(seed),
                                            "settings": risk["settings"]}, src)
    write_json(out_json, risk)
    fits, or_table = risk_tables(risk)
    if out_csv is not None:
        write_text_atomic(out_csv, or_table.to_csv(index=False, float_format="%.10g"))
    if out_md is not None:
        ci = f"{100 * float(confidence):g} %"
        write_text_atomic(out_md, _synthetic_line(synthetic) + "## Fits\n\n" + to_markdown(fits, "{:.3g}")
                          + f"\n## Odds ratio per SD ({ci} intervals; ml: maximum likelihood, Wald; firth: "
                          "profile penalised likelihood)\n\n" + to_markdown(or_table, "{:.3g}"))
    blk = risk["all"]
    if "components" in blk:
        ors = ", ".join(f"{c['name'][4:]} {c['odds_ratio']} ({c['or_ci_low']}-{c['or_ci_high']}, "
                        f"p {c['lr_pvalue']})" for c in blk["components"])
        log(f"risk model ({blk['status']}, {blk['estimator']}) on {blk['n']} landings ({blk['n_injury_prone']} injury prone): odds ratio per SD {ors}; "
            f"cross-validated AUC logistic {blk['cv']['logistic_auc']}, boosted trees {blk['cv']['boosting_auc']}"
            + (f" ({blk['cv']['boosting_note']})" if blk["cv"].get("boosting_note") else ""))
        if blk["separation"]["separated"]:
            log("separation: " + ", ".join(f"{k[4:]} {v}" for k, v in blk["separation"]["directions"].items()
                                           if v != "finite"))
    else:
        log(f"risk model: {blk['status']} ({blk['n']} landings, {blk['n_injury_prone']} injury prone)")
    fig = fig_risk(df, risk, caption_note=note)
    save_outputs(fig, out_pdf, caption_txt, risk_caption(risk, synthetic), dpi, log)
    return risk


def run_compare_variants(classification_csvs: Sequence[str | os.PathLike], variants: Sequence[str],
                         thresholds: Mapping[str, float], recording_json, out_json, out_pdf, caption_txt, *,
                         noise_floor: str | None, confidence: float, dpi: int = 150, log: Log = stamp,
                         out_csv=None, out_md=None, summary_jsons: Sequence[str | os.PathLike] | None = None) -> dict:
    """Compare every sweep variant with base, landing by landing
    (:func:`skiacl.study.paired.compare_variants`); write paired.json, its figure and, when given,
    its summary table (:func:`skiacl.study.paired.paired_summary`) as CSV and Markdown.
    paired.json's ``provenance`` names every classification and, given, every variant's summary.json."""
    if list(variants)[:1] != ["base"] or len(variants) != len(classification_csvs):
        raise ValueError("run_compare_variants: one classification per variant, base first")
    tables = {v: read_classification(p) for v, p in zip(variants, classification_csvs)}
    out = compare_variants(tables, noise_floor=noise_floor, confidence=float(confidence))
    syn, note = figure_context(recording_json)
    out.update({"threshold_base": float(thresholds["base"]), "thresholds": {k: float(v) for k, v in thresholds.items()},
                "synthetic_recording": syn})
    src = {f"classification_{v}": p for v, p in zip(variants, classification_csvs)}
    src.update({f"summary_{v}": p for v, p in zip(variants, summary_jsons or [])})
    out["provenance"] = result_provenance({"confidence": float(confidence), "noise_floor": noise_floor,
                                           "thresholds": out["thresholds"]}, src)
    write_json(out_json, out)
    tab = paired_summary(out)
    if out_csv is not None:
        write_text_atomic(out_csv, tab.to_csv(index=False, float_format="%.10g"))
    if out_md is not None:
        write_text_atomic(out_md, _synthetic_line(syn) + f"Each variant against base, landing by landing "
                          f"({100 * float(confidence):g} % intervals; peak shifts in N).\n\n" + to_markdown(tab, "{:.3g}"))
    for v, r in out["variants"].items():
        pd_ = r["peak_difference"]
        log(f"{v} vs base: {r['n_paired']} paired landings; {len(r['became_injury_prone'])} became injury prone, "
            f"{len(r['became_non_injury_prone'])} ceased (McNemar exact p {r['mcnemar_exact_pvalue']:.3g}); fraction "
            f"difference {r['fraction_difference']:+.3f} ({r['fraction_difference_ci_low']:+.3f} to "
            f"{r['fraction_difference_ci_high']:+.3f}); peak shift HL {pd_.get('hl_shift')} N "
            f"({pd_.get('hl_ci_low')} to {pd_.get('hl_ci_high')}), Wilcoxon p {pd_.get('pvalue')}"
            + (f"; above the noise floor: {r['above_noise_floor']}" if "above_noise_floor" in r else "")
            + (f"; {beyond_error_line(r)}" if r.get("n_with_numerical_error") else ""))
        if "same_optimum" in r:
            log(f"{v} (the noise floor): {same_optimum_line(r['same_optimum'])}")
    fig = fig_paired(out, tables["base"], caption_note=note)
    save_outputs(fig, out_pdf, caption_txt, paired_caption(out, syn), dpi, log)
    return out
