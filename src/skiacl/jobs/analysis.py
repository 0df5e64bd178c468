"""Rules of ``workflow/rules/analysis.smk``: classification (``classify``), the posture tables
(``statistics``) and the medoid landings (checkpoint ``medoids``), Steps 3 and 4 of the study."""
from __future__ import annotations

import os
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from ..figures.captions import mark_synthetic
from ..ocp.records import OK_STATUS
from ..study.audit import audit_records, audit_summary
from ..study.certify import certify_summary
from ..study.classify import classify, numerical_bounds, summary
from ..study.medoid import medoid_summary
from ..study.stats import exclusion_note, write_tables
from ..study.store import content_hash, read_landings
from .environment import Log, read_json, stamp, write_csv, write_json
from .provenance import result_provenance

__all__ = ["run_classify", "run_statistics", "run_medoids", "read_classification", "count_retried",
           "audit_fields", "landing_summary"]


def count_retried(attempts: Sequence[str], status: Sequence[str] | None = None) -> int:
    """Landings solved only after a fallback (a homotopy step, or the warm start after the
    continuation lost its branch) and, when ``status`` is given, with a converged or acceptable
    result (a landing that failed after the fallback is counted as failed, not as retried)."""
    ok = [True] * len(attempts) if status is None else [str(s) in OK_STATUS for s in status]
    return int(sum(1 for a, good in zip(attempts, ok) if good and _fell_back(str(a))))


def _fell_back(attempts: str) -> bool:
    """Whether a landing's attempts (joined with ";") went past its first path: a homotopy step, or
    the warm start after the continuation lost its branch ("fallback"). Continuation steps and
    audit entries do not count."""
    return any(x.startswith("homotopy") or x == "fallback" for x in attempts.split(";"))


# columns of the landing table that are wall-clock data (not reproducible): left out of the CSV
_TIMING_COLUMNS = ("wall_seconds",)


def run_classify(landings_h5: str | os.PathLike, reference_json: str | os.PathLike, out_csv: str | os.PathLike,
                 out_json: str | os.PathLike, *, acl_threshold_n: float, confidence: float, variant: str = "base",
                 solve_source: str | None = None, log: Log = stamp) -> dict:
    """Classify every landing (peak ACL per knee; injury prone if either exceeds ``acl_threshold_n`` N;
    failed solves excluded explicitly) and write the table (CSV) and a summary (JSON: counts,
    injury-prone fraction with its Clopper-Pearson interval, converged / acceptable / failed /
    retried counts (retried: solved only after the homotopy fallback), every failed landing with
    its index, status, IPOPT return status and attempts (``failed_landings``), the reference's
    status, which variant's solves were analysed, and ``provenance``: the settings, versions and
    commit of this job and the provenance of the landings and the reference,
    :func:`skiacl.jobs.provenance.result_provenance`)."""
    df = read_landings(landings_h5)
    c = classify(df, acl_threshold_n)
    s = landing_summary(df, acl_threshold_n, confidence, log)
    ref = read_json(reference_json)
    failed = df[~c["included"].to_numpy(bool)]
    s.update({"variant": variant, "landings_from_variant": solve_source or variant,
              "n_retried": count_retried(df["attempts"], df["status"]),
              "failed_landings": [{"index": int(r["index"]), "status": str(r["status"]),
                                   "return_status": str(r["return_status"]), "attempts": str(r["attempts"])}
                                  for _, r in failed.iterrows()],
              "status_counts": {str(k): int(v) for k, v in df["status"].value_counts().sort_index().items()},
              "return_status_counts": {str(k): int(v) for k, v in
                                       df["return_status"].value_counts().sort_index().items()},
              "iterations_total": int(df["iterations"].clip(lower=0).sum()),
              "reference_status": ref["status"], "reference_return_status": ref["return_status"],
              "synthetic_recording": bool(ref.get("synthetic_recording", False)),
              "landings_content_sha256": content_hash(landings_h5)})
    s["provenance"] = result_provenance({"threshold": float(acl_threshold_n), "confidence": float(confidence),
                                         "variant": variant, "landings_from_variant": solve_source or variant},
                                        {"landings": landings_h5, "reference": reference_json})
    tab = c.drop(columns=[k for k in _TIMING_COLUMNS if k in c])
    write_csv(tab, out_csv)
    write_json(out_json, s)
    log(f"{s['n_total']} landings: {s['n_converged']} converged, {s['n_acceptable']} acceptable, "
        f"{s['n_failed']} failed, {s['n_retried']} retried; {s['n_injury_prone']} of {s['n_included']} included "
        f"injury prone (> {acl_threshold_n:g} N)")
    return s


def failure_causes(df: pd.DataFrame) -> list[dict]:
    """The failed landings' causes as their certification found them (``failure:<cause>:<why>``
    entries, :func:`skiacl.ocp.diagnose.diagnose_failure`); a failed landing without one (not
    certified) has cause "not diagnosed"."""
    out = []
    for _, r in df[~df["status"].isin(OK_STATUS)].iterrows():
        cause, why = "not diagnosed", "its starts were not solved (study.certify.failed off)"
        for e in str(r["attempts"]).split(";"):
            if e.startswith("failure:"):
                _, cause, why = (e.split(":", 2) + ["", ""])[:3]
        out.append({"index": int(r["index"]), "return_status": str(r["return_status"]), "cause": cause, "why": why})
    return out


def error_bar_kinds(df: pd.DataFrame) -> dict:
    """How each included landing's error bar was obtained: measured (the last change between two
    mesh levels), enveloped (the envelope of the level its refinement stopped at, by level), or
    none (not refined)."""
    inc = df["status"].isin(OK_STATUS).to_numpy(bool)
    lvl = df["error_envelope_level"].to_numpy(int) if "error_envelope_level" in df else np.full(len(df), -1)
    known = np.isfinite(df["peak_error_r"].to_numpy(float)) if "peak_error_r" in df else np.zeros(len(df), bool)
    env = inc & (lvl >= 0)
    return {"n_error_measured": int((inc & known & (lvl < 0)).sum()), "n_error_enveloped": int(env.sum()),
            "n_error_enveloped_by_level": {str(int(k)): int((env & (lvl == k)).sum()) for k in sorted(set(lvl[env]))},
            "n_error_none": int((inc & ~known).sum())}


def landing_summary(df: pd.DataFrame, acl_threshold_n: float, confidence: float, log: Log = stamp,
                    failed_both_ways: bool = True) -> dict:
    """The numbers of a set of landings (a table of :func:`skiacl.study.store.read_landings`)
    that ``summary.json`` gives, and two log lines: the counts and injury-prone fraction with its
    Clopper-Pearson interval (:func:`skiacl.study.classify.summary`), the audit's fields
    (:func:`audit_fields`), the fraction's numerical bounds (the landings within their mesh error
    of the threshold and the audit's class disagreements, :func:`skiacl.study.classify.numerical_bounds`)
    and the certification's (:func:`skiacl.study.certify.certify_summary`). Shared by the classify
    job and ``skiacl progress``, so that an interim report and the final summary of the same
    landings agree."""
    s = summary(df, acl_threshold_n, confidence)
    s.update(audit_fields(df, acl_threshold_n, confidence, log))
    also = s.get("audit_class_differs_indices", [])
    s.update(numerical_bounds(classify(df, acl_threshold_n), also, confidence, failed_both_ways=failed_both_ways))
    s.update(certify_summary(df, acl_threshold_n, confidence, also))
    s.update(error_bar_kinds(df))
    s["failed_causes"] = failure_causes(df)
    log(_numerical_line(s))
    log(_certify_line(s))
    return s


def _numerical_line(s: Mapping) -> str:
    """One log line: the injury-prone fraction with its sampling interval and numerical bounds."""
    head = (f"injury prone {100 * s['fraction']:.1f} % ({100 * s['confidence']:.0f} % CI "
            f"{100 * s['ci_low']:.1f}-{100 * s['ci_high']:.1f} %)")
    src = "mesh refinement" if s["numerical_error_estimated"] else "no mesh-error estimate (ocp.refinement off)"
    return (f"{head}; numerical bounds {100 * s['fraction_numerical_low']:.1f}-{100 * s['fraction_numerical_high']:.1f} % "
            f"({s['n_numerically_uncertain']} landings within their numerical error of the threshold, "
            f"{s['n_uncertain_from_audit']} more from the audit"
            + (f", {s['n_failed_in_bounds']} failed counted both ways" if s.get("n_failed_in_bounds") else "")
            + f"; {src})")


def _certify_line(s: Mapping) -> str:
    """One log line: what certification did, and the fraction before it (both intervals)."""
    if not s["n_certified"]:
        return "certification: no landing certified (study.certify off, or none in the band)"
    return (f"certification: {s['n_certified']} landings certified, {s['n_certify_other_solution']} reported "
            f"from another start (lower J2), class changed on {s['n_certify_class_changed']} "
            f"{s['certify_class_changed_indices']}, {s['n_certify_ties']} ties; before certification "
            f"{s['certify_before_n_injury_prone']} of {s['certify_before_n_included']} injury prone, "
            f"{100 * s['certify_before_fraction']:.1f} % (CI {100 * s['certify_before_ci_low']:.1f}-"
            f"{100 * s['certify_before_ci_high']:.1f} %, numerical bounds "
            f"{100 * s['certify_before_fraction_numerical_low']:.1f}-"
            f"{100 * s['certify_before_fraction_numerical_high']:.1f} %)")


def audit_fields(df, acl_threshold_n: float, confidence: float, log: Log) -> dict:
    """The classification-stability audit's summary fields (:func:`skiacl.study.audit.audit_summary`)
    from the audit entries in the landings' attempts, and one log line."""
    a = audit_summary(audit_records(df, acl_threshold_n), confidence)
    if a["audit_n"]:
        log(f"audit: {a['audit_n']} landings from {', '.join(a['audit_starts']) or 'no other start'}; class of the "
            f"branch solution differs from the lowest-J2 start's on {a['audit_class_differs']} of "
            f"{a['audit_n_compared']} ({100 * a['audit_class_differs_fraction']:.0f} %, "
            f"{100 * confidence:.0f} % CI {100 * a['audit_class_differs_ci_low']:.0f}-"
            f"{100 * a['audit_class_differs_ci_high']:.0f} %); branch solution not the lowest J2 on "
            f"{a['audit_branch_not_lowest_j2']} (median excess {100 * a['audit_j2_excess_median']:.1f} %, "
            f"max {100 * a['audit_j2_excess_max']:.1f} %)")
    else:
        log("audit: no audited landings (study.audit selects none)")
    return a


#: Columns every classification table has (the later analyses read them).
CLASSIFICATION_COLUMNS = ("index", "status", "return_status", "attempts", "included", "injury_prone",
                          "peak_acl_max", "peak_leg")
_BOOL_COLUMNS = ("included", "injury_prone", "certified", "certify_tie", "numerically_uncertain", "mesh_converged")


def read_classification(path: str | os.PathLike):
    """The classification table written by :func:`run_classify` as a DataFrame. A table without
    one of :data:`CLASSIFICATION_COLUMNS`, or with a flag column holding anything but True/False
    (an empty cell too: the classify job writes every flag), is refused with the file, the column
    and the row (the data row's number, 1 = the first below the header)."""
    df = pd.read_csv(path, float_precision="round_trip")
    missing = [c for c in CLASSIFICATION_COLUMNS if c not in df]
    if missing:
        raise ValueError(f"{path}: not a classification table: missing column(s) {', '.join(missing)}")
    df["peak_leg"] = df["peak_leg"].astype(object).where(df["peak_leg"].notna(), None)
    for col in _BOOL_COLUMNS:
        if col not in df:
            continue
        if df[col].dtype != bool:
            vals = df[col].astype(object)
            ok = vals.isin([True, False, "True", "False"])
            if not ok.all():
                row = int(ok.to_numpy().argmin())
                raise ValueError(f"{path}: column {col}, row {row + 1}: {vals.iloc[row]!r} is not True or False")
            vals = vals.map({True: True, False: False, "True": True, "False": False})
            df[col] = vals.astype(bool)
            continue
        df[col] = df[col].astype(bool)
    for col in ("status", "return_status", "attempts"):
        df[col] = df[col].fillna("").astype(str)
    return df


def run_statistics(classification_csv: str | os.PathLike, recording_json: str | os.PathLike,
                   outdir: str | os.PathLike, *, digits: int = 1, log: Log = stamp) -> dict:
    """Posture variables at IGC, Table 1 (medians and quartiles per group, Mann-Whitney U) and
    Table 2 (Spearman against the peak ACL force) as CSV, Markdown and LaTeX in ``outdir``."""
    df = read_classification(classification_csv)
    synthetic = bool(read_json(recording_json).get("synthetic", False))
    captions = {"table1": mark_synthetic("Posture at initial ground contact (deg): median [Q1, Q3] of the "
                                         "injury-prone and non-injury-prone landings, Mann-Whitney U test.",
                                         synthetic),
                "table2": mark_synthetic("Spearman rank correlation of the posture at initial ground contact "
                                         "with the peak ACL force.", synthetic)}
    paths = write_tables(df, outdir, digits=int(digits), captions=captions)
    log(exclusion_note(df))
    if "certified" in df and df["certified"].astype(bool).any():
        cert = df[df["certified"].astype(bool)]
        log(f"the tables use the certified solution of {len(cert)} landings near the threshold (the lowest J2 "
            f"over the audit's starts): indices {', '.join(map(str, cert['index'].astype(int)))}")
    log(f"wrote {', '.join(sorted(paths))} to {outdir}")
    return paths


def run_medoids(classification_csv, out_json, *, log: Log = stamp) -> dict:
    """Each group's medoid landing (:mod:`skiacl.study.medoid`: nearest the group's median IGC
    posture in SD units) with the group's medians and SDs, written as JSON
    (``{group: {index, distance, n_candidates, peak_leg, posture, median, sd, variables}}``)."""
    s = medoid_summary(read_classification(classification_csv))
    write_json(out_json, s)
    log("medoid landings: " + ", ".join(f"{g} {v['index']} (of {v['n_candidates']})" for g, v in s.items()))
    return s
