"""Fill README.md's generated blocks with numbers read from the JSON that measured them.

    python docs/gen_readme.py            # rewrites the blocks in README.md
    python docs/gen_readme.py --check    # exit 1 if a block is not what this writes

A block sits between ``<!-- BEGIN generated: NAME (docs/gen_readme.py) -->`` and
``<!-- END generated: NAME -->``; everything outside the blocks is hand-written and left alone.
tests/test_docs.py runs ``--check``, so a regenerated result file without a regenerated README
fails the tests. The numbers go through docs/jsonnum.py, the formatter of the documentation site.

Blocks:

- ``time``: how long the main job takes on 2 cores. From ``bench/results/study_cost.json``
  (bench/study_cost.py: the reference job's wall time plus 24 landings' mean CPU over 2 cores)
  where that file exists, else the measurement of the version that made it (no file holds it).
- ``summary``: the default study's result: from ``bench/results/study_cost.json`` (``fraction.new``)
  where that file compares the whole study, else from its certified summary (``DEFAULT_STUDY``).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import jsonnum as N  # noqa: E402

README = N.ROOT / "README.md"
STUDY_COST = "bench/results/study_cost.json"
DEFAULT_STUDY = "bench/results/certify_default_study.json"  # also docs/results/default.md
#: the current version's default study, run from a fresh clone with the README's first command
#: (its results/base/summary.json, and run.json: the command's measured seconds)
CURRENT = "bench/results/default_study/summary.json"
CURRENT_RUN = "bench/results/default_study/run.json"


def block_time() -> str:
    if N.exists(CURRENT_RUN):
        return (f"Time on 2 cores: the main job took **{N.text(CURRENT_RUN, 'total_min', 0)} min** from a fresh clone, "
                f"the install included ({N.text(CURRENT_RUN, 'install_s', 0)} s of it; skiacl "
                f"{N.resolve(CURRENT_RUN, 'skiacl_version')}, `{CURRENT_RUN}`: "
                f"{N.resolve(CURRENT_RUN, 'conditions')}); the tests about 10 min (`bash .ci/run`, version 0.12.0).")
    if N.exists(STUDY_COST):
        est = N.estimate(STUDY_COST, "new.mean_cpu_per_landing_s", 24, 2, "reference_wall_s", "min")
        return (f"Time on 2 cores: **about {N.fmt(est, 0)} min** for the main job's study, estimated from "
                f"`{STUDY_COST}` (skiacl {N.version(STUDY_COST)}: the reference job's "
                f"{N.text(STUDY_COST, 'reference_wall_s', 0)} s plus 24 landings at "
                f"{N.text(STUDY_COST, 'new.mean_cpu_per_landing_s', 0)} s of CPU each, over 2 cores), plus the "
                "install; the tests about 12 min (`bash .ci/run`, version 0.8.0).")
    return ("Time on 2 cores: the main job took **47 min 40 s** from a fresh clone, the install included "
            "(version 0.8.0, measured at 6c4a800; version 0.9.0 is being measured by `bench/study_cost.py`); "
            "the tests about **12 min** (`bash .ci/run`, version 0.8.0).")


def _full_study_cost() -> bool:
    """study_cost.json exists and compares the whole default study (not only finished shards)."""
    return N.exists(STUDY_COST) and N.resolve(STUDY_COST, "shards_compared") == "all (landings.h5)"


def _readers(path: str, prefix: str = ""):
    """(number, percent) renderers of the keys under ``prefix`` of the JSON ``path``."""
    def number(key, digits=None, scale=1.0):
        return N.text(path, f"{prefix}{key}", digits, scale)

    def percent(key):
        return number(key, 1, 100.0)
    return number, percent


def block_summary() -> str:
    if N.exists(CURRENT):  # the current version's default study, run from a fresh clone
        C = CURRENT
        c, cp = _readers(C)

        return "\n".join([
            f"- **{c('n_injury_prone')} of {c('n_included')} included landings are injury prone: {cp('fraction')} %**"
            f" ({c('n_total')} solved; {c('n_failed')} failed, excluded from the fraction, counted both ways in "
            "its numerical bounds);",
            f"- sampling interval (Clopper–Pearson 95 %) **{cp('ci_low')}–{cp('ci_high')} %**; numerical bounds "
            f"**{cp('fraction_numerical_low')}–{cp('fraction_numerical_high')} %** "
            f"({c('n_numerically_uncertain')} landing(s) numerically uncertain);",
            f"- {c('n_certified')} landings certified near the threshold, {c('n_certify_class_changed')} changed class; "
            f"error bars: {c('n_error_measured')} measured, {c('n_error_enveloped')} from the mesh-error envelope.",
            "",
            f"From `{C}` (the default study, skiacl {N.resolve(C, 'provenance.skiacl_version')}; SYNTHETIC recording).",
        ])
    if _full_study_cost():  # the current pipeline's own default study (bench/study_cost.py)
        C = STUDY_COST
        c, cp = _readers(C, "fraction.new.")

        return "\n".join([
            f"- **{c('n_injury_prone')} of {c('n_included')} included landings are injury prone: {cp('fraction')} %**;",
            f"- sampling interval (Clopper–Pearson 95 %) **{cp('ci.0')}–{cp('ci.1')} %**; numerical bounds "
            f"**{cp('numerical_bounds.0')}–{cp('numerical_bounds.1')} %** ({c('n_numerically_uncertain')} landing(s) "
            f"numerically uncertain, {c('n_failed_in_bounds')} failed landing(s) counted both ways).",
            "",
            f"From `{C}` (the default study run by skiacl "
            f"{N.resolve(C, 'runs.new_provenance.skiacl_version')}, compared there with the version before it).",
        ])
    S = DEFAULT_STUDY
    t, p = _readers(S, "summary.")

    return "\n".join([
        f"- **{t('n_injury_prone')} of {t('n_included')} included landings are injury prone: {p('fraction')} %**"
        f" ({t('n_total')} solved; the rest failed and are excluded);",
        f"- sampling interval (Clopper–Pearson 95 %) **{p('ci_low')}–{p('ci_high')} %**; numerical bounds "
        f"**{p('fraction_numerical_low')}–{p('fraction_numerical_high')} %** "
        f"({t('n_numerically_uncertain')} landing(s) numerically uncertain);",
        f"- {t('n_certified')} landings certified near the threshold, {t('n_certify_class_changed')} changed class; "
        f"before certification {t('certify_before_n_injury_prone')} of {t('certify_before_n_included')} "
        f"({p('certify_before_fraction')} %).",
        "",
        f"From `{S}` (shards solved by version {N.resolve(S, 'study_version')}, certified by skiacl "
        f"{N.version(S)}).",
    ])


BLOCKS = {"time": block_time, "summary": block_summary}


def render(text: str) -> str:
    for name, fn in BLOCKS.items():
        pat = re.compile(rf"(<!-- BEGIN generated: {name} \(docs/gen_readme.py\) -->\n)(.*?)(<!-- END generated: {name} -->)",
                         re.S)
        if not pat.search(text):
            raise SystemExit(f"README.md has no generated block {name!r}")
        text = pat.sub(lambda m: m.group(1) + fn() + "\n" + m.group(3), text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    old = README.read_text()
    new = render(old)
    if a.check:
        if new != old:
            print("README.md's generated blocks are out of date; run: python docs/gen_readme.py", file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    print("wrote README.md's generated blocks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
