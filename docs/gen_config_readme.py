"""Write config/README.md from the study configuration's JSON Schema.

    python docs/gen_config_readme.py            # writes config/README.md
    python docs/gen_config_readme.py --check    # exit 1 if config/README.md is not what this writes

Every key of ``config/schema/config.schema.yaml`` gets one row: its dotted name, type, default
(and the value ``config/config.yaml`` sets where it differs), unit, allowed range and the
schema's description, which carries the reason for the default ([estimate]: ...). The schema is
the single source: tests/test_docs.py checks that the committed config/README.md is this
script's output, so a schema change without a regenerated README fails the tests.

Units: the schema has no unit keyword, so the unit is read from an ``x-unit`` key where one is
given, else from the key's suffix (``_s``, ``_deg``, ``_m``, ``_hz``, ``mem_mb``, ...), else from a
unit in parentheses in the description ("(s)", "(N)", "(m per kN)"), else from the section's
description ("Times in s, ..."); "–" where none applies (counts, flags, names).

Only the standard library and PyYAML (a dependency of skiacl) are needed.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema" / "config.schema.yaml"
CONFIG = ROOT / "config" / "config.yaml"
OUT = ROOT / "config" / "README.md"

SUFFIX_UNITS = (("_m_per_kn", "m/kN"), ("_deg", "deg"), ("_hz", "Hz"), ("_mb", "MB"), ("_s", "s"),
                ("_m", "m"), ("_n", "N"))
NAME_UNITS = {"runtime": "min", "runtime_per_landing": "min", "threshold": "N", "sd_deg": "deg"}
# keys whose unit neither their name nor their own description states (the section's description
# or the glossary does); an ``x-unit`` in the schema takes precedence over this table
KNOWN_UNITS = {
    "ocp.sigma.hip_x": "m", "ocp.sigma.hip_y": "m", "ocp.sigma.trunk": "deg", "ocp.sigma.hip": "deg",
    "ocp.sigma.knee": "deg", "ocp.sigma.ankle": "deg", "ocp.w_mus": "1",
    "study.sd_deg.trunk": "deg", "study.sd_deg.hip": "deg", "study.sd_deg.knee": "deg", "study.sd_deg.ankle": "deg",
    "ocp.continuation.initial_step": "1 (share of ε)", "ocp.continuation.min_step": "1 (share of ε)",
    "study.confidence": "1", "study.audit.fraction": "1", "study.certify.band": "1 (× threshold)",
    "figures.animation.fps": "1/s",
}
# a unit in parentheses at a word boundary of the description, e.g. "collocation step h (s)"
DESC_UNIT = re.compile(r"\((s|N|Hz|1|m|deg|rad|radians|minutes|m per kN|m, slope frame|m, x forward, y up|"
                       r"deg, [^)]*|s, [^)]*|N, [^)]*)\)")


def _fmt(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if abs(v) < 1e-3 and v != 0 else f"{v:g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v, ensure_ascii=False, separators=(", ", ": "))
    return str(v)


def _cell(text: str) -> str:
    """One Markdown table cell: single line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def type_of(node: dict) -> str:
    if "enum" in node:
        return "enum"
    t = node.get("type")
    if isinstance(t, list):
        return " or ".join(t)
    if t == "array":
        items = node.get("items", {})
        inner = items.get("type") or ("enum" if "enum" in items else "")
        if not inner and "oneOf" in items:
            inner = " or ".join(o.get("type", "name") for o in items["oneOf"])
        return f"array of {inner}" if inner else "array"
    if t is None and "oneOf" in node:
        return " or ".join(o.get("type", "enum") for o in node["oneOf"])
    return t or "any"


def bounds(node: dict) -> str:
    parts = []
    lo, lo_ex = node.get("minimum"), node.get("exclusiveMinimum")
    hi, hi_ex = node.get("maximum"), node.get("exclusiveMaximum")
    if lo is not None:
        parts.append(f"≥ {_fmt(lo)}")
    if lo_ex is not None:
        parts.append(f"> {_fmt(lo_ex)}")
    if hi is not None:
        parts.append(f"≤ {_fmt(hi)}")
    if hi_ex is not None:
        parts.append(f"< {_fmt(hi_ex)}")
    return ", ".join(parts)


def range_of(node: dict) -> str:
    if "enum" in node:
        return "one of " + ", ".join(f"`{_fmt(v)}`" for v in node["enum"])
    out = []
    b = bounds(node)
    if b:
        out.append(b)
    if node.get("type") == "array" or "items" in node:
        n_lo, n_hi = node.get("minItems"), node.get("maxItems")
        if n_lo is not None and n_lo == n_hi:
            out.append(f"{n_lo} items")
        elif n_lo is not None or n_hi is not None:
            out.append(f"{n_lo or 0}–{n_hi if n_hi is not None else '∞'} items")
        items = node.get("items", {})
        ib = bounds(items)
        if ib:
            out.append(f"each {ib}")
        if "enum" in items:
            out.append("each one of " + ", ".join(f"`{_fmt(v)}`" for v in items["enum"]))
        if items.get("x-expected"):
            out.append(f"each {items['x-expected']}")
    if "minLength" in node:
        out.append("non-empty" if node["minLength"] == 1 else f"at least {node['minLength']} characters")
    if "propertyNames" in node and "pattern" in node["propertyNames"]:
        pn = node["propertyNames"]
        out.append(pn.get("x-expected") or f"keys matching `{pn['pattern']}`")
    if node.get("x-expected") and "propertyNames" not in node:
        out.append(node["x-expected"])
    return "; ".join(out)


def unit_of(key: str, node: dict, section_desc: str) -> str:
    if node.get("x-unit"):
        return node["x-unit"]
    if key in KNOWN_UNITS:
        return KNOWN_UNITS[key]
    name = key.rsplit(".", 1)[-1]
    if name in NAME_UNITS:
        return NAME_UNITS[name]
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    desc = node.get("description", "")
    m = re.match(r"(N|s|m|deg|Hz): ", desc)  # "N: each knee's peak change is relative to ..."
    if m:
        return m.group(1)
    m = DESC_UNIT.search(desc)
    if m:
        u = m.group(1)
        return {"radians": "rad", "minutes": "min", "m per kN": "m/kN"}.get(u, u.split(",")[0])
    if (node.get("description", "").strip() == "minutes"):
        return "min"
    if "in minutes" in section_desc and name == "runtime":
        return "min"
    return "–"


def leaves(node: dict, prefix: str, section_desc: str = ""):
    """(dotted key, node, inherited description) for every key, objects included."""
    props = node.get("properties", {})
    for name, child in props.items():
        key = f"{prefix}.{name}" if prefix else name
        yield key, child, section_desc
        desc = child.get("description", "") or section_desc
        if "properties" in child:
            yield from leaves(child, key, desc)
        ap = child.get("additionalProperties")
        if isinstance(ap, dict) and "properties" in ap:
            yield from leaves(ap, f"{key}.<name>", desc)


def config_value(cfg: dict, key: str):
    cur = cfg
    for part in key.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return _MISSING
        cur = cur[part]
    return cur


_MISSING = object()


def render(schema: dict, shipped: dict) -> str:
    lines = [
        "# Configuration reference",
        "",
        "<!-- Generated by docs/gen_config_readme.py from config/schema/config.schema.yaml; do not edit.",
        "     Regenerate with: python docs/gen_config_readme.py -->",
        "",
        "The study is configured by `config/config.yaml`, merged with any `--configfile` given to",
        "Snakemake (later files win; give only the keys that differ) and validated against",
        "`config/schema/config.schema.yaml` (JSON Schema draft 2020-12) while the workflow is parsed:",
        "defaults are filled in, and unknown keys, wrong types and out-of-range values stop the",
        "workflow naming the key and the file. Model parameters (masses, muscles, skis, snow, ACL",
        "model) are not here: they live in `config/model.yaml` and are listed with unit and source in",
        "`docs/parameters.md`.",
        "",
        "Example files: `config/test.yaml` (3 landings, a smoke test), `config/paper.yaml` (the",
        "paper's n = 1000 on a 10 ms mesh), `config/study200.yaml`, `config/sweep_demo.yaml` (a sweep",
        "of four variants with a noise floor), `config/sweep_symmetry.yaml`, `config/twin.yaml` (the",
        "twin experiment).",
        "",
        "Columns: **default** is the schema's; **config.yaml** is the value `config/config.yaml` sets",
        "where it differs from the default (what the default study runs); **range** is what the schema",
        "accepts (contradictions between keys, such as `ocp.continuation.min_step` ≤ `initial_step`,",
        "are checked beside it, see the descriptions); the description gives the reason for the",
        "default where there is one.",
        "",
    ]
    top = schema.get("properties", {})
    for section, node in top.items():
        lines += [f"## `{section}`", ""]
        scalar = "properties" not in node and not (
            isinstance(node.get("additionalProperties"), dict) and "properties" in node["additionalProperties"])
        if node.get("description") and not scalar:
            lines += [_cell(node["description"]), ""]
        lines += ["| key | type | default | config.yaml | unit | range | description |",
                  "|---|---|---|---|---|---|---|"]
        rows = [(section, node, "")] if scalar else []
        rows += list(leaves({"properties": {section: node}}, ""))[1:]
        for key, child, sdesc in rows:
            default = _fmt(child["default"]) if "default" in child else ""
            if "properties" in child and child.get("default") == {}:
                default = "(section)"
            shipped_v = config_value(shipped, key)
            in_cfg = "" if shipped_v is _MISSING or ("default" in child and shipped_v == child["default"]) \
                or isinstance(shipped_v, dict) else _fmt(shipped_v)
            lines.append("| " + " | ".join(_cell(c) for c in (
                f"`{key}`", type_of(child), f"`{default}`" if default and default != "(section)" else default,
                f"`{in_cfg}`" if in_cfg else "", unit_of(key, child, sdesc or node.get("description", "")),
                range_of(child), child.get("description", ""))) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the committed file instead of writing it")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--schema", type=Path, default=SCHEMA, help="the schema to document (default: the repository's)")
    ap.add_argument("--config", type=Path, default=CONFIG, help="the shipped study config (default: config/config.yaml)")
    a = ap.parse_args(argv)
    text = render(yaml.safe_load(a.schema.read_text()), yaml.safe_load(a.config.read_text()) or {})
    if a.check:
        if not a.out.exists() or a.out.read_text() != text:
            print(f"{a.out} is out of date with {a.schema}; run: python docs/gen_config_readme.py",
                  file=sys.stderr)
            return 1
        return 0
    a.out.write_text(text)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
