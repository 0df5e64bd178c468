"""Numbers quoted in the documentation, read from the JSON (or CSV) file that measured them.

One formatter for the documentation site (docs/macros.py, mkdocs-macros) and the generated
blocks of README.md (docs/gen_readme.py), so that a number reads the same everywhere and follows
its file when the file is regenerated. Paths are relative to the repository root.

On the site every number is wrapped as

    <span class="jnum" data-src="bench/results/x.json" data-key="summary.fraction"
          data-scale="100" data-digits="1">27.3</span>

and tests/test_docs.py parses the built HTML for these spans and checks each printed value
against its file, independently of this formatter (to the printed digits).

Keys are dotted paths into the JSON (``summary.fraction``, ``records.0.j2``); ``len:KEY`` is the
length of a list; ``count:LIST:FIELD=VALUE`` how many of its items have that field's value
(several conditions separated by commas); for a CSV the key is ``ROW/COLUMN`` (row: a 0-based index, or
``COLUMN=VALUE`` selecting the first row whose COLUMN reads VALUE).
"""
from __future__ import annotations

import csv
import html
import json
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


class NumberError(KeyError):
    """A number the docs quote is not where they say it is."""


@lru_cache(maxsize=None)
def load(path: str):
    p = ROOT / path
    if not p.exists():
        raise NumberError(f"{path}: no such file (quoted by the docs)")
    if p.suffix == ".csv":
        with p.open(newline="") as f:
            return list(csv.DictReader(f))
    return json.loads(p.read_text())


def exists(path: str) -> bool:
    return (ROOT / path).exists()


def key_text(key) -> str:
    """A key as the span's data-key: dotted, or a JSON list where a part holds a dot."""
    return json.dumps(list(key), ensure_ascii=False) if isinstance(key, (list, tuple)) else key


def resolve(path: str, key):
    """The value at ``key`` in the file ``path`` (see the module docstring); ``key`` may be a
    list of parts instead of a dotted string, for keys that hold dots themselves."""
    data = load(path)
    if isinstance(key, str) and key.startswith("["):
        key = json.loads(key)
    if isinstance(key, (list, tuple)):
        parts, length = [str(k) for k in key], False
        if parts and parts[0].startswith("len:"):
            parts[0], length = parts[0][4:], True
        return _walk(path, data, parts, length, key_text(key))
    if isinstance(data, list) and data and isinstance(data[0], dict) and "/" in key:  # CSV
        row, col = key.split("/", 1)
        if "=" in row:
            c, v = row.split("=", 1)
            rows = [r for r in data if r.get(c) == v]
            if not rows:
                raise NumberError(f"{path}: no row with {c} = {v}")
            r = rows[0]
        else:
            r = data[int(row)]
        if col not in r:
            raise NumberError(f"{path}: no column {col!r}")
        return _number(r[col])
    if key.startswith("count:"):  # count:LIST:FIELD=VALUE[,FIELD=VALUE]: items of LIST that match
        _, lst, cond = key.split(":", 2)
        items = _walk(path, data, lst.split("."), False, key)
        pairs = [c.split("=", 1) for c in cond.split(",")]
        return sum(all(str(x.get(f)) == v for f, v in pairs) for x in items if isinstance(x, dict))
    length = key.startswith("len:")
    return _walk(path, data, (key[4:] if length else key).split("."), length, key)


def _walk(path: str, data, parts, length: bool, key: str):
    cur = data
    for part in parts:
        if isinstance(cur, list) and "=" in part:  # the first item whose field reads the value
            f, v = part.split("=", 1)
            hit = [x for x in cur if isinstance(x, dict) and str(x.get(f)) == v]
            if not hit:
                raise NumberError(f"{path}: {key}: no item with {f} = {v}")
            cur = hit[0]
        elif isinstance(cur, list):
            try:
                cur = cur[int(part)]
            except (ValueError, IndexError) as e:
                raise NumberError(f"{path}: {key}: no item {part!r}") from e
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise NumberError(f"{path}: no key {key!r} (at {part!r})")
    return len(cur) if length else cur


def _number(text: str):
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def fmt(value, digits: int | str | None = None, scale: float = 1.0, sep: bool = False) -> str:
    """``value * scale`` with ``digits`` decimals (None: an integer as it is, a float to 3
    significant digits; "e1": scientific with one decimal, as 4.0e-32; "g2": 2 significant
    digits), thin-space thousands separators when ``sep``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    v = value * scale
    if isinstance(digits, str):
        s = f"{v:.{int(digits[1:])}{digits[0]}}"
        if "e" in s:  # 4e-32 and 4e2, not 4e+02
            m, e = s.split("e")
            s = f"{m}e{int(e)}"
    elif digits is None:
        if isinstance(v, int) or float(v).is_integer() and abs(v) >= 1:
            s = f"{int(round(v)):,d}" if sep else f"{int(round(v))}"
        else:
            s = f"{v:.3g}"
    else:
        s = f"{v:,.{digits}f}" if sep else f"{v:.{digits}f}"
    if s.startswith("-"):
        s = "−" + s[1:]
    return s.replace(",", "\u2009")


def text(path: str, key: str, digits: int | None = None, scale: float = 1.0, sep: bool = False) -> str:
    return fmt(resolve(path, key), digits, scale, sep)


def span(path: str, key: str, digits: int | None = None, scale: float = 1.0, sep: bool = False) -> str:
    """The number as an HTML span that names its source (checked by tests/test_docs.py)."""
    attrs = {"class": "jnum", "data-src": path, "data-key": key_text(key), "data-scale": repr(float(scale)),
             "data-digits": "" if digits is None else str(digits)}
    a = " ".join(f'{k}="{html.escape(v, quote=True)}"' for k, v in attrs.items())
    return f"<span {a}>{text(path, key, digits, scale, sep)}</span>"


VERSION_KEYS = ("provenance.skiacl_version", "versions.skiacl", "skiacl_version", "provenance.version_skiacl",
                "provenance.versions.skiacl")
COMMIT_KEYS = ("provenance.git_commit", "git_commit", "provenance.commit", "versions.git_commit")


def version(path: str, fallback: str | None = None) -> str:
    """Which skiacl version (and commit, where recorded) wrote ``path``: from the file's own
    provenance, else ``fallback`` (for files written before they carried it)."""
    v = c = None
    for k in VERSION_KEYS:
        try:
            v = resolve(path, k)
            break
        except NumberError:
            continue
    for k in COMMIT_KEYS:
        try:
            c = resolve(path, k)
            break
        except NumberError:
            continue
    if v is None:
        if fallback is None:
            raise NumberError(f"{path}: records no skiacl version; give the docs a fallback naming it")
        return fallback
    return f"{v} (commit {str(c)[:7]})" if c and c != "unknown" else str(v)


def md_table(path: str, columns: list[str] | None = None, headers: list[str] | None = None,
             digits: dict | None = None, wrap=None) -> str:
    """A CSV as a Markdown table; numeric cells through ``wrap`` (span or text)."""
    rows = load(path)
    cols = columns or list(rows[0].keys())
    heads = headers or cols
    digits = digits or {}
    wrap = wrap or text
    out = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(cols)]
    for i, r in enumerate(rows):
        cells = []
        for c in cols:
            v = _number(r[c])
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                cells.append(wrap(path, f"{i}/{c}", digits.get(c, 3 if isinstance(v, float) else None)))
            else:
                cells.append(str(r[c]))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def estimate(path: str, per_landing_key, n: int, cores: int, reference_key=None, unit: str = "h") -> float:
    """Wall time of a study of ``n`` landings on ``cores`` cores: the reference job's wall
    seconds (``reference_key``, or none) plus n × the CPU seconds per landing / cores, in
    ``unit`` ("h" or "min"). An estimate: it assumes every core busy with one solve."""
    ref = float(resolve(path, reference_key)) if reference_key else 0.0
    seconds = ref + n * float(resolve(path, per_landing_key)) / cores
    return seconds / (3600.0 if unit == "h" else 60.0)


def estimate_span(path: str, per_landing_key, n: int, cores: int, reference_key=None, unit: str = "h",
                  digits: int = 1) -> str:
    """:func:`estimate` as a span that names its inputs (tests/test_docs.py recomputes it)."""
    v = estimate(path, per_landing_key, n, cores, reference_key, unit)
    attrs = {"class": "jnum", "data-src": path, "data-kind": "estimate", "data-key": key_text(per_landing_key),
             "data-reference-key": key_text(reference_key) if reference_key else "", "data-n": str(n),
             "data-cores": str(cores), "data-unit": unit, "data-scale": "1.0", "data-digits": str(digits)}
    a = " ".join(f'{k}="{html.escape(val, quote=True)}"' for k, val in attrs.items())
    return f"<span {a}>{fmt(v, digits)}</span>"
