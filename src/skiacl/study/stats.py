"""Posture variables at initial ground contact and the paper's Tables 1 and 2 (docs/method/study.md, Step 4).

Posture variables per landing (degrees, paper convention: flexion +, trunk forward lean +):
``trunk``; ``hip_p``, ``knee_p``, ``ankle_p`` of the leg with the (larger) peak ACL force;
``hip_cl``, ``knee_cl``, ``ankle_cl`` of the contralateral leg; ``hip_diff``, ``knee_diff``,
``ankle_diff`` = P − CL.

Table 1: per variable, median and quartiles [Q1, Q3] (``numpy.percentile``, linear
interpolation) of the injury-prone and the non-injury-prone landings, and the two-sided
Mann–Whitney U test (``scipy.stats.mannwhitneyu``, ``method="auto"``: exact for small samples
without ties, else the normal approximation with tie and continuity corrections).
Table 2: Spearman rank correlation (``scipy.stats.spearmanr``) of each variable with the peak
ACL force ``peak_acl_max``.

Only included landings (converged or acceptable) enter; the excluded ones (failed solves) are
counted and their reasons given in every table file (:func:`exclusion_note`: columns
``n_landings``, ``n_excluded``, ``excluded`` of the CSV, a line under the Markdown and LaTeX
tables). A landing without initial ground contact (NaN posture) is dropped for that variable,
and the ``note`` column says so. A group
with fewer than 2 values (Table 1) or fewer than 3 pairs (Table 2), or constant input, gives NaN
statistics and a note instead of an error.
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from ..fileio import write_text_atomic

__all__ = ["VARIABLES", "LABELS", "GROUPS", "posture_variables", "group_medians", "table1", "table2",
           "exclusions", "exclusion_note", "display_table1", "display_table2", "to_markdown", "to_latex",
           "write_tables"]

VARIABLES = ("trunk", "hip_p", "knee_p", "ankle_p", "hip_cl", "knee_cl", "ankle_cl",
             "hip_diff", "knee_diff", "ankle_diff")
LABELS = {"trunk": "Trunk", "hip_p": "Hip (P)", "knee_p": "Knee (P)", "ankle_p": "Ankle (P)",
          "hip_cl": "Hip (CL)", "knee_cl": "Knee (CL)", "ankle_cl": "Ankle (CL)",
          "hip_diff": "Hip diff (P-CL)", "knee_diff": "Knee diff (P-CL)", "ankle_diff": "Ankle diff (P-CL)"}
GROUPS = ("injury_prone", "non_injury_prone")
_JOINTS = ("hip", "knee", "ankle")


def _require_classified(df: pd.DataFrame) -> None:
    missing = [c for c in ("included", "injury_prone", "peak_leg", "peak_acl_max") if c not in df]
    if missing:
        raise ValueError(f"columns {missing} missing: pass the table through skiacl.study.classify.classify first")


def posture_variables(df: pd.DataFrame) -> pd.DataFrame:
    """Posture variables (deg) of every landing of a classified table (see
    :func:`skiacl.study.classify.classify`), with ``index``, ``included``, ``injury_prone``,
    ``peak_leg`` and ``peak_acl_max`` carried along. Rows without a peak leg (excluded
    landings) get NaN variables."""
    _require_classified(df)
    out = pd.DataFrame({k: df[k].to_numpy() for k in ("index", "included", "injury_prone", "peak_leg",
                                                      "peak_acl_max") if k in df}, index=df.index)
    leg = df["peak_leg"].to_numpy(dtype=object)
    is_r, is_l = leg == "r", leg == "l"
    out["trunk"] = np.where(is_r | is_l, df["igc_trunk"].to_numpy(float), np.nan)
    for j in _JOINTS:
        r, l = df[f"igc_{j}_r"].to_numpy(float), df[f"igc_{j}_l"].to_numpy(float)
        out[f"{j}_p"] = np.where(is_r, r, np.where(is_l, l, np.nan))
        out[f"{j}_cl"] = np.where(is_r, l, np.where(is_l, r, np.nan))
    for j in _JOINTS:
        out[f"{j}_diff"] = out[f"{j}_p"] - out[f"{j}_cl"]
    return out


def _groups(df: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    pv = posture_variables(df)
    pv = pv[pv["included"].astype(bool)]
    ip = pv["injury_prone"].astype(bool)
    return pv, {"injury_prone": pv[ip], "non_injury_prone": pv[~ip]}


def group_medians(df: pd.DataFrame) -> dict:
    """Median posture variables (deg) per group, ``{"injury_prone": {...}, "non_injury_prone":
    {...}}`` (NaN for an empty group): the postures of the Figure 3c/d stick figures."""
    _, groups = _groups(df)
    return {g: {v: (float(np.nanmedian(d[v])) if d[v].notna().any() else float("nan")) for v in VARIABLES}
            for g, d in groups.items()}


def _describe(x: np.ndarray) -> tuple[float, float, float]:
    if x.size == 0:
        return (np.nan, np.nan, np.nan)
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    return float(med), float(q1), float(q3)


def table1(df: pd.DataFrame) -> pd.DataFrame:
    """Table 1: one row per posture variable with, for each group g in
    (``injury_prone``, ``non_injury_prone``), ``n_g``, ``median_g``, ``q1_g``, ``q3_g`` (deg), then
    the Mann–Whitney ``U`` (of the injury-prone sample), its two-sided ``p`` and a ``note``."""
    from scipy.stats import mannwhitneyu

    _, groups = _groups(df)
    rows = []
    for v in VARIABLES:
        row: dict = {"variable": v}
        notes, samples = [], {}
        for g, d in groups.items():
            x = d[v].to_numpy(float)
            nan = int(np.isnan(x).sum())
            if nan:
                notes.append(f"{nan} {g.replace('_', '-')} landing(s) without IGC dropped")
            x = x[~np.isnan(x)]
            samples[g] = x
            row[f"n_{g}"] = int(x.size)
            row[f"median_{g}"], row[f"q1_{g}"], row[f"q3_{g}"] = _describe(x)
        small = [f"{g.replace('_', '-')} (n={samples[g].size})" for g in GROUPS if samples[g].size < 2]
        u = p = np.nan
        if small:
            notes.append("no test: fewer than 2 values in " + ", ".join(small))
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                res = mannwhitneyu(samples["injury_prone"], samples["non_injury_prone"], alternative="two-sided")
            u, p = float(res.statistic), float(res.pvalue)
            if not np.isfinite(p):
                notes.append("p undefined (all values tied)")
        row["U"], row["p"], row["note"] = u, p, "; ".join(notes)
        rows.append(row)
    return pd.DataFrame(rows)


def table2(df: pd.DataFrame) -> pd.DataFrame:
    """Table 2: per posture variable the Spearman ``rho`` and two-sided ``p`` against
    ``peak_acl_max`` over all included landings with that variable defined; ``n`` pairs, ``note``."""
    from scipy.stats import spearmanr

    pv, _ = _groups(df)
    y_all = pv["peak_acl_max"].to_numpy(float)
    rows = []
    for v in VARIABLES:
        x = pv[v].to_numpy(float)
        ok = np.isfinite(x) & np.isfinite(y_all)
        notes = []
        if (~ok).sum():
            notes.append(f"{int((~ok).sum())} landing(s) without IGC dropped")
        x, y = x[ok], y_all[ok]
        rho = p = np.nan
        if x.size < 3:
            notes.append(f"no correlation: fewer than 3 pairs (n={x.size})")
        elif np.all(x == x[0]) or np.all(y == y[0]):
            notes.append("no correlation: constant input")
        else:
            res = spearmanr(x, y)
            rho, p = float(res.statistic), float(res.pvalue)
        rows.append({"variable": v, "n": int(x.size), "rho": rho, "p": p, "note": "; ".join(notes)})
    return pd.DataFrame(rows)


def exclusions(df: pd.DataFrame) -> dict:
    """The landings of a classified table that the statistics leave out (not ``included``:
    status other than converged or acceptable): ``n_landings``, ``n_included``, ``n_excluded``,
    ``indices`` (global landing indices) and ``reasons`` (``"<status>: <return_status>"`` ->
    count, most frequent first)."""
    _require_classified(df)
    inc = df["included"].astype(bool).to_numpy()
    exc = df[~inc]
    rs = exc["return_status"].astype(str) if "return_status" in exc else pd.Series([""] * len(exc), index=exc.index)
    keys = [f"{st}: {r}" if r else str(st) for st, r in zip(exc["status"].astype(str), rs)]
    counts = pd.Series(keys, dtype=object).value_counts(sort=False) if keys else pd.Series(dtype=int)
    reasons = dict(sorted(((str(k), int(v)) for k, v in counts.items()), key=lambda kv: (-kv[1], kv[0])))
    idx = exc["index"].astype(int).tolist() if "index" in exc else np.flatnonzero(~inc).tolist()
    return {"n_landings": int(len(df)), "n_included": int(inc.sum()), "n_excluded": int((~inc).sum()),
            "indices": idx, "reasons": reasons}


def exclusion_note(df: pd.DataFrame, max_indices: int = 20) -> str:
    """One sentence saying how many landings the statistics exclude and why, e.g.
    ``"Excluded: 1 of 3 landings (solve not converged): failed: Infeasible_Problem_Detected (1);
    landing index 2."``; ``"Excluded: none (all 3 landings converged or acceptable)."``"""
    e = exclusions(df)
    if not e["n_excluded"]:
        return f"Excluded: none (all {e['n_landings']} landings converged or acceptable)."
    reasons = ", ".join(f"{k} ({v})" for k, v in e["reasons"].items())
    idx = e["indices"]
    shown = ", ".join(map(str, idx[:max_indices])) + (f", ... ({len(idx) - max_indices} more)"
                                                      if len(idx) > max_indices else "")
    return (f"Excluded: {e['n_excluded']} of {e['n_landings']} landings (solve not converged): {reasons}; "
            f"landing ind{'ices' if len(idx) > 1 else 'ex'} {shown}.")


# ----------------------------------------------------------------------------- presentation
def _fmt_p(p: float) -> str:
    if not np.isfinite(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _fmt(x: float, digits: int) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}f}"


def display_table1(t1: pd.DataFrame, digits: int = 1) -> pd.DataFrame:
    """Table 1 as the paper prints it: variable, ``median [Q1, Q3]`` per group (deg), p."""
    heads = {}
    for g in GROUPS:
        n = int(t1[f"n_{g}"].max()) if len(t1) else 0
        heads[g] = f"{'Injury prone' if g == 'injury_prone' else 'Non-injury prone'} (n = {n})"
    rows = []
    for _, r in t1.iterrows():
        row = {"Variable (deg)": LABELS.get(r["variable"], r["variable"])}
        for g in GROUPS:
            row[heads[g]] = (f"{_fmt(r[f'median_{g}'], digits)} [{_fmt(r[f'q1_{g}'], digits)}, "
                             f"{_fmt(r[f'q3_{g}'], digits)}]")
        row["p"] = _fmt_p(r["p"])
        rows.append(row)
    out = pd.DataFrame(rows)
    if (t1["note"] != "").any():
        out["Note"] = t1["note"].to_numpy()
    return out


def display_table2(t2: pd.DataFrame, digits: int = 2) -> pd.DataFrame:
    """Table 2 as printed: variable, n, Spearman rho, p."""
    out = pd.DataFrame({"Variable (deg)": [LABELS.get(v, v) for v in t2["variable"]], "n": t2["n"].astype(int),
                        "rho": [_fmt(x, digits) for x in t2["rho"]], "p": [_fmt_p(x) for x in t2["p"]]})
    if (t2["note"] != "").any():
        out["Note"] = t2["note"].to_numpy()
    return out


def _cell(x, floatfmt: str) -> str:
    if isinstance(x, (float, np.floating)):
        return "n/a" if not np.isfinite(x) else floatfmt.format(x)
    return str(x)


def to_markdown(table: pd.DataFrame, floatfmt: str = "{:.4g}") -> str:
    """A DataFrame as a GitHub-flavoured Markdown table (floats with ``floatfmt``, NaN as n/a)."""
    def esc(s: str) -> str:
        return s.replace("|", "\\|").replace("\n", " ")
    cols = [esc(str(c)) for c in table.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in table.itertuples(index=False):
        lines.append("| " + " | ".join(esc(_cell(x, floatfmt)) for x in row) + " |")
    return "\n".join(lines) + "\n"


_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
                  "<": r"\textless{}", ">": r"\textgreater{}"}


def _latex_escape(s: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in s)


def to_latex(table: pd.DataFrame, floatfmt: str = "{:.4g}", caption: str | None = None,
             label: str | None = None, note: str | None = None) -> str:
    """A DataFrame as a LaTeX ``tabular`` (wrapped in a ``table`` float when a caption or label is
    given); plain ``\\hline`` rules, special characters escaped, no packages needed. ``note`` is
    set in small type under the tabular."""
    spec = "l" + "r" * (len(table.columns) - 1)
    body = [r"\begin{tabular}{" + spec + "}", r"\hline",
            " & ".join(_latex_escape(str(c)) for c in table.columns) + r" \\", r"\hline"]
    for row in table.itertuples(index=False):
        body.append(" & ".join(_latex_escape(_cell(x, floatfmt)) for x in row) + r" \\")
    body += [r"\hline", r"\end{tabular}"]
    if note:
        body += [r"\par\smallskip{\footnotesize " + _latex_escape(note) + "}"]
    if caption is None and label is None:
        return "\n".join(body) + "\n"
    out = [r"\begin{table}[htbp]", r"\centering"]
    if caption is not None:
        out.append(r"\caption{" + _latex_escape(caption) + "}")
    if label is not None:
        out.append(r"\label{" + label + "}")
    return "\n".join(out + body + [r"\end{table}"]) + "\n"


def write_tables(df: pd.DataFrame, outdir: str | os.PathLike, *, digits: int = 1,
                 captions: Mapping[str, str] | None = None) -> dict[str, Path]:
    """Compute Tables 1 and 2 of a classified landing table and write, each atomically,
    ``table1.csv`` / ``table2.csv`` (full numbers), ``.md`` and ``.tex`` (formatted as printed)
    into ``outdir``. Every file says how many landings were excluded and why
    (:func:`exclusion_note`; CSV columns ``n_landings``, ``n_excluded``, ``excluded``).
    ``captions`` may give LaTeX captions for ``table1``/``table2``. Returns
    ``{"table1.csv": path, ...}``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    captions = dict(captions or {})
    t1, t2 = table1(df), table2(df)
    exc, note = exclusions(df), exclusion_note(df)
    shown = {"table1": (t1, display_table1(t1, digits)), "table2": (t2, display_table2(t2))}
    paths = {}
    for name, (raw, disp) in shown.items():
        raw = raw.assign(n_landings=exc["n_landings"], n_excluded=exc["n_excluded"], excluded=note)
        texts = {"csv": raw.to_csv(index=False, float_format="%.10g"), "md": to_markdown(disp) + "\n" + note + "\n",
                 "tex": to_latex(disp, caption=captions.get(name), label=f"tab:{name}" if name in captions else None,
                                 note=note)}
        for ext, text in texts.items():
            p = outdir / f"{name}.{ext}"
            write_text_atomic(p, text)
            paths[f"{name}.{ext}"] = p
    return paths
