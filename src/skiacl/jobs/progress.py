"""An interim look at a study or sweep that is still running (``skiacl progress``): which shards
are finished, the injury-prone fraction of the landings finished so far, and the paired
comparison of the variants over the landings finished in all of them; with ``--risk`` also each
variant's risk model (:func:`skiacl.study.risk.risk_analysis`) fitted to its finished landings.

Not a rule of the workflow: it reads the shard files the workflow has written so far and writes
nothing under ``results/`` unless asked (``--json``). A shard counts as finished when its final
file exists (the certified shard when the variant certifies, else the solved shard) and its
provenance says it belongs to this config (its ``config_hash`` and, when certified, its
``certify_config_hash``); a file of another config is reported as stale and left out.

Why an interim estimate is fair: landing i's perturbation is drawn from its own seed, independent
of every other landing and of the order the shards run in, so the landings of the finished
shards are a random sample of the study's perturbation distribution. Their fraction and its
Clopper-Pearson interval, and the paired tests over them, are valid for that smaller sample; the
intervals only narrow as shards finish. Every output says ``interim`` until the study is complete.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import pandas as pd

from ..study.classify import classify
from ..study.paired import compare_variants
from ..study.risk import risk_analysis
from ..study.store import read_landings, read_provenance
from ..variants import all_solve_sources, certified_shard_hash, final_shard_paths, noise_floor_variant, variant_configs
from .analysis import landing_summary
from .environment import Log, stamp

__all__ = ["finished_landings", "study_progress", "progress_lines", "same_optimum_line", "beyond_error_line", "risk_line"]


def finished_landings(name: str, cfg: Mapping, sources: Mapping, results: str | os.PathLike) \
        -> tuple[pd.DataFrame | None, dict]:
    """The landing table (as :func:`skiacl.study.store.read_landings`) of variant ``name``'s
    finished shards, or None if none is finished, and the shards' state: ``finished``, ``stale``
    (a file of another config), ``solved_not_certified`` and ``missing`` shard numbers, and for a
    missing shard whose job has stored landing checkpoints, their count
    (``checkpointed_landings``, {shard: landings}; not counted in any number until the shard is written).
    A shard's file is the variant's :func:`skiacl.variants.final_shard_paths`; it counts when its
    ``config_hash`` and, certified, its ``certify_config_hash`` are this config's."""
    src = sources[name]
    paths = final_shard_paths(name, cfg, sources, results)
    cert_hash = certified_shard_hash(src["certify"]) if src["certify"] else None
    state: dict = {"n_shards": len(paths), "finished": [], "stale": [], "solved_not_certified": [], "missing": [],
                   "checkpointed_landings": {}}
    frames = []
    for k, p in enumerate(map(Path, paths)):
        if p.exists():
            prov = read_provenance(p)
            if prov.get("config_hash") == src["shard_hash"] and \
                    (cert_hash is None or prov.get("certify_config_hash") == cert_hash):
                state["finished"].append(k)
                frames.append(read_landings(p))
            else:
                state["stale"].append(k)
        elif cert_hash is not None and (Path(results) / src["solves"] / "shards" / p.name).exists():
            state["solved_not_certified"].append(k)
        else:
            state["missing"].append(k)
            cp = Path(results) / src["solves"] / "shards" / f"shard_{k}.partial"
            n_cp = len(list(cp.glob("landing_*.h5"))) if cp.is_dir() else 0
            if n_cp:  # a shard job under way (or interrupted): its landings stored so far
                state["checkpointed_landings"][k] = n_cp
    return (pd.concat(frames, ignore_index=True) if frames else None), state


def _quiet(message: str) -> None:
    """A log that drops the per-landing-set lines of :func:`skiacl.jobs.analysis.landing_summary`."""


def study_progress(config: Mapping, results: str | os.PathLike = "results", *, risk: bool = False,
                   log: Log = stamp) -> dict:
    """The interim state of every variant of the validated workflow ``config`` (module
    docstring): per variant its shards' state and :func:`skiacl.study.classify.summary` of the
    finished landings, with their numerical bounds and the audit's and certification's fields
    (:func:`skiacl.jobs.analysis.landing_summary`, the same numbers the classify job writes to
    ``summary.json``); with two or more variants, :func:`skiacl.study.paired.compare_variants`
    over the landings finished in every variant (``paired``; None before base and one variant
    share a finished landing). With ``risk``, each variant's entry gets ``risk``: the risk model
    of its finished landings, as the risk_model rule fits it (the variant's ``study.risk``
    settings, folds seeded by ``study.seed``)."""
    results = Path(results)
    variants = variant_configs(config)
    sources = all_solve_sources(variants)
    out: dict = {"variants": {}, "paired": None}
    tables = {}
    for name, cfg in variants.items():
        df, state = finished_landings(name, cfg, sources, results)
        st = cfg["study"]
        entry = {"n": int(st["n"]), **state, "summary": None}
        if df is not None:
            entry["summary"] = landing_summary(df, st["threshold"], st["confidence"], log=_quiet)
            tables[name] = classify(df, st["threshold"])
            if risk:
                entry["risk"] = risk_analysis(tables[name], confidence=float(st["confidence"]), seed=int(st["seed"]),
                                              settings=st["risk"])
        out["variants"][name] = entry
        log(f"{name}: {len(state['finished'])} of {state['n_shards']} shards finished"
            + (f", {entry['summary']['n_total']} landings" if df is not None else ""))
    out["interim"] = not all(len(v["finished"]) == v["n_shards"] for v in out["variants"].values())
    if "base" in tables and len(tables) > 1:
        common = set.intersection(*(set(t["index"].astype(int)) for t in tables.values()))
        if common:
            sub = {v: t[t["index"].astype(int).isin(common)] for v, t in tables.items()}
            out["paired"] = compare_variants(sub, noise_floor=noise_floor_variant(config),
                                             confidence=float(config["study"]["confidence"]))
            out["paired"]["indices"] = sorted(int(i) for i in common)
    return out


def _pct(x, signed: bool = False) -> str:
    """A fraction as a percentage with one decimal ("n/a" for None or NaN)."""
    return "n/a" if x is None or x != x else (f"{100 * x:+.1f} %" if signed else f"{100 * x:.1f} %")


def same_optimum_line(o: Mapping) -> str:
    """One line on whether base and the noise-floor variant reached the same optimum
    (:func:`skiacl.study.paired.same_optimum`)."""
    med = lambda v: "n/a" if v is None else f"{v:.0f} N"  # noqa: E731
    j2 = "n/a" if o["median_abs_rel_j2_difference"] is None else f"{100 * o['median_abs_rel_j2_difference']:.2g} %"
    within = f"J2 within {100 * o['same_j2']:.2g} %" + (" plus both mesh errors" if o.get("same_optimum_includes_mesh_error") else "")
    return (f"same optimum as base ({within}) on {o['n_same_optimum']} of {o['n']}; "
            f"lower J2 in the noise variant on {o['n_variant_lower_j2']}, in base on {o['n_base_lower_j2']}; median "
            f"|J2 difference| {j2}; median |peak difference| {med(o['median_abs_peak_difference_same_optimum'])} at "
            f"the same optimum, {med(o['median_abs_peak_difference_other_optimum'])} at another")


def beyond_error_line(r: Mapping) -> str:
    """How many of a paired comparison's landings (:func:`skiacl.study.paired.compare_pair`)
    changed by more than their own numerical error bar, and the median bar."""
    return (f"changed by more than its numerical error on {r['n_beyond_numerical_error']} of "
            f"{r['n_with_numerical_error']} landings (median error {r['median_peak_difference_error']:.0f} N)")


def _landings(n: int) -> str:
    """"1 landing", "n landings"."""
    return f"{n} landing" + ("" if n == 1 else "s")


def risk_line(r: Mapping) -> str:
    """One line on a risk model (:func:`skiacl.study.risk.risk_analysis`'s ``all`` block): its
    landings, estimator, separation, the odds ratio per SD (interval, LR p) of each component in
    the order of their LR p, and the cross-validated AUCs."""
    head = f"{r['n']} landings, {r['n_injury_prone']} injury prone"
    if "components" not in r:
        return f"{head}: {r['status']}"
    est = "Firth (separated)" if r["separation"]["separated"] else \
        ("Firth (no maximum-likelihood fit)" if r["estimator"].startswith("Firth") else r["estimator"])
    p = lambda v: "n/a" if v is None else f"{v:.2g}"  # noqa: E731
    rows = sorted(r["components"], key=lambda c: (c["lr_pvalue"] is None, c["lr_pvalue"] or 0.0))
    ors = ", ".join(f"{c['name'][4:]} {c['odds_ratio']:.3g} ({c['or_ci_low']:.3g}-{c['or_ci_high']:.3g}, p {p(c['lr_pvalue'])})"
                    for c in rows)
    cv = r["cv"]
    auc = lambda v: "n/a" if v is None else f"{v:.2f}"  # noqa: E731
    trees = auc(cv["boosting_auc"]) + (" (too few landings per fold for a split)" if cv.get("boosting_note") else "")
    return (f"{head}; {est}; odds ratio per SD {ors}; cross-validated AUC logistic {auc(cv['logistic_auc'])}, "
            f"boosted trees {trees}")


def progress_lines(p: Mapping) -> list[str]:
    """A short text report of :func:`study_progress`'s result."""
    head = "INTERIM (the study is not finished): " if p["interim"] else "complete: "
    lines = [head + "landings of the finished shards only; intervals narrow as shards finish"]
    for name, v in p["variants"].items():
        s = v["summary"]
        extra = "".join(f", {k.replace('_', ' ')} {v[k]}" for k in ("stale", "solved_not_certified") if v[k])
        extra += "".join(f", shard {k} under way ({_landings(c)} stored)" for k, c in v.get("checkpointed_landings", {}).items())
        if s is None:
            lines.append(f"{name}: 0 of {v['n_shards']} shards finished{extra}")
            continue
        lines.append(f"{name}: {len(v['finished'])} of {v['n_shards']} shards finished ({s['n_total']} of {v['n']} "
                     f"landings, {s['n_failed']} failed){extra}; {s['n_injury_prone']} of {s['n_included']} injury "
                     f"prone, {_pct(s['fraction'])} (sampling CI {_pct(s['ci_low'])} to {_pct(s['ci_high'])}; "
                     f"numerical bounds {_pct(s['fraction_numerical_low'])} to {_pct(s['fraction_numerical_high'])}, "
                     f"{_landings(len(s['numerically_uncertain_indices']))} whose class could flip)")
        if v.get("risk"):
            lines.append(f"  risk model: {risk_line(v['risk']['all'])}")
    if p["paired"]:
        lines.append(f"paired over the {len(p['paired']['indices'])} landings finished in every variant:")
        for name, r in p["paired"]["variants"].items():
            d = r["peak_difference"]
            hl = "n/a" if d.get("hl_shift") is None else \
                f"{d['hl_shift']:+.0f} N ({d['hl_ci_low']:+.0f} to {d['hl_ci_high']:+.0f})"
            line = (f"  {name} vs base: {r['n_paired']} paired; became injury prone {len(r['became_injury_prone'])}, "
                    f"ceased {len(r['became_non_injury_prone'])} (McNemar exact p {r['mcnemar_exact_pvalue']:.3g}); "
                    f"fraction difference {_pct(r['fraction_difference'], True)} "
                    f"({_pct(r['fraction_difference_ci_low'], True)} to {_pct(r['fraction_difference_ci_high'], True)}); "
                    f"peak shift (Hodges-Lehmann) {hl}")
            if "above_noise_floor" in r:
                line += f"; above the noise floor: {r['above_noise_floor']} (p {r['noise_abs_change_pvalue']:.3g})"
            if r.get("n_with_numerical_error"):
                line += f"; {beyond_error_line(r)}"
            lines.append(line)
            if "same_optimum" in r:
                lines.append("    " + same_optimum_line(r["same_optimum"]))
    return lines
