"""Rule of ``workflow/rules/sweep.smk``: the injury-prone fraction of every study variant side by
side (``sweep``)."""
from __future__ import annotations

import os
from typing import Sequence

from ..fileio import write_text_atomic
from ..figures.captions import caption
from ..figures.study import fig_sweep
from ..study.classify import sweep_table
from ..study.stats import to_markdown
from .environment import Log, read_json, stamp
from .figures import figure_context, save_outputs

__all__ = ["run_sweep"]


def run_sweep(summary_jsons: Sequence[str | os.PathLike], variants: Sequence[str], descriptions: Sequence[str],
              recording_json, out_csv, out_md, out_pdf, caption_txt, *, dpi: int = 150, log: Log = stamp) -> None:
    """Compare the injury-prone fraction across the sweep's variants (table and figure), each with its
    sampling interval and its numerical bounds (from the classify job's ``summary.json``)."""
    if len(summary_jsons) != len(variants) or len(variants) != len(descriptions):
        raise ValueError("run_sweep: one summary and one description per variant")
    sums = {}
    for v, p in zip(variants, summary_jsons):
        s = read_json(p)
        for k in ("fraction", "ci_low", "ci_high", "fraction_numerical_low", "fraction_numerical_high",
                  "median_peak_acl_error"):  # JSON null (no included landing, no error estimate) -> NaN
            s[k] = float("nan") if s.get(k) is None else float(s[k])
        sums[v] = s
    tab = sweep_table(sums)
    tab.insert(1, "description", list(descriptions))
    keep = ["variant", "description", "n_total", "n_included", "n_failed", "n_retried", "n_injury_prone",
            "fraction", "ci_low", "ci_high", "n_numerically_uncertain", "n_uncertain_from_audit",
            "fraction_numerical_low", "fraction_numerical_high", "median_peak_acl_error", "threshold", "confidence",
            "reference_status"]
    tab = tab[[c for c in keep if c in tab]]
    synthetic, note = figure_context(recording_json)
    write_text_atomic(out_csv, tab.to_csv(index=False, float_format="%.10g"))
    write_text_atomic(out_md, to_markdown(tab))
    fig = fig_sweep(tab, caption_note=note)
    first = next(iter(sums.values()))
    text = caption("sweep", synthetic, threshold=float(first["threshold"]), confidence=float(first["confidence"]))
    save_outputs(fig, out_pdf, caption_txt, text, dpi, log)
    log(f"sweep of {len(variants)} variants written to {out_csv}, {out_md}")
