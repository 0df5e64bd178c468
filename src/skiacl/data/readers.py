"""Reading a recording's text: the CSV and OpenSim ``.mot``/``.sto`` tables, the JSON side-car and
the reading options, and the column mapping (presets, renames, signs) with its column checks.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from skiacl.data.format import COLUMNS, CSV_REQUIRED_META, RecordingError, fail
from skiacl.data.opensim import GROUND_TARGETS, preset_columns

@dataclass
class _Table:
    path: Path
    header: list[str]
    rows: list[tuple[int, list[str]]]      # (line number in the file, cells)



def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{path}: not a UTF-8 text file ({exc})") from None


def parse_csv(path: Path) -> _Table:
    """The CSV file's header and non-blank rows (cells stripped), with their line numbers."""
    text = _read_text(path)
    if not text.strip():
        fail(path, "file is empty")
    header, rows = None, []
    for lineno, cells in enumerate(csv.reader(io.StringIO(text)), start=1):
        cells = [c.strip() for c in cells]
        if not any(cells):
            continue
        if header is None:
            header = (lineno, cells)
        else:
            rows.append((lineno, cells))
    return _Table(path, header[1], rows)


def parse_opensim(path: Path) -> tuple[_Table, dict[str, str]]:
    """An OpenSim ``.mot``/``.sto`` file: its table (tab- or white-space-separated) and the
    ``key=value`` lines of the header up to ``endheader``."""
    text = _read_text(path)
    if not text.strip():
        fail(path, "file is empty")
    lines = text.splitlines()
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        fail(path, "no 'endheader' line: not an OpenSim .mot/.sto file")
    header_keys: dict[str, str] = {}
    for ln in lines[:end]:
        if "=" in ln:
            key, value = ln.split("=", 1)
            header_keys[key.strip()] = value.strip()
    body = [(i + 1, ln) for i, ln in enumerate(lines) if i > end and ln.strip()]
    if not body:
        fail(path, "no column header after 'endheader'")
    sep = "\t" if "\t" in body[0][1] else None

    def split(text: str) -> list[str]:
        text = text.rstrip()          # trailing tabs of some exporters; ends of lines
        return [c.strip() for c in text.split(sep)] if sep else text.split()

    header = split(body[0][1])
    rows = [(lineno, split(ln)) for lineno, ln in body[1:]]
    return _Table(path, header, rows), header_keys


def header_value(keys: Mapping[str, str], name: str) -> str | None:
    """The value of header key ``name`` (case-insensitive), None if absent."""
    for k, v in keys.items():
        if k.lower() == name.lower():
            return v
    return None


@dataclass
class _Mapping:
    """How the file's header maps to recording columns."""

    names: list[str]              # target name per kept field
    signs: list[float]
    keep: list[int]               # field index in the file per kept field
    dropped: list[str]            # file columns not used
    labels: dict[str, str]        # target -> "column 'knee_angle_r' (read as -knee_r)"


def _check_targets(columns: Mapping[str, str | None], allowed: tuple[str, ...], what: str) -> None:
    for src, dst in columns.items():
        if dst is None:
            continue
        if not isinstance(dst, str) or dst.lstrip("-") not in allowed:
            raise ValueError(f"{what} {src!r} -> {dst!r}: target must be one of "
                             f"{', '.join(allowed)} (optionally prefixed with '-') or None")
        if dst == "-time":
            raise ValueError(f"{what}: time cannot be negated")


def apply_mapping(table: _Table, columns: Mapping[str, str | None] | None,
                  preset: str | None = None, drop_unmapped: bool = False) -> _Mapping:
    """Rename/negate/drop header names by the preset and the user's ``columns`` (the user's
    entries win). A user key that is not in the file is an error; with ``drop_unmapped`` file
    columns that neither map nor carry a recording name are dropped (listed in ``dropped``)."""
    allowed = COLUMNS + GROUND_TARGETS
    user = dict(columns or {})
    _check_targets(user, allowed, "columns mapping")
    missing = [k for k in user if k not in table.header]
    if missing:
        shown = ", ".join(table.header[:12]) + (", ..." if len(table.header) > 12 else "")
        fail(table.path, f"columns mapping names {', '.join(map(repr, missing))}, not in the "
             f"file's header (which has: {shown}); check the spelling")
    mapping = {**preset_columns(preset), **user}
    names, signs, keep, dropped, labels = [], [], [], [], {}
    for i, name in enumerate(table.header):
        if name in mapping:
            dst = mapping[name]
            if dst is None:
                dropped.append(name)
                continue
            sign = -1.0 if dst.startswith("-") else 1.0
            target = dst.lstrip("-")
        elif drop_unmapped and name not in allowed:
            dropped.append(name)
            continue
        else:
            sign, target = 1.0, name
        names.append(target)
        signs.append(sign)
        keep.append(i)
        if target != name or sign < 0:
            labels[target] = f"column '{name}' (read as {'-' if sign < 0 else ''}{target})"
    return _Mapping(names, signs, keep, dropped, labels)


def check_columns(table: _Table, m: _Mapping, ground: bool = False, opensim: bool = False) -> None:
    """Empty, duplicate, unknown and missing columns. OpenSim files (``opensim``) may carry the
    ground-frame targets; with ``ground`` they stand in for hip_x, hip_y and trunk (the frame
    transform computes them). The CSV format has exactly the recording's columns."""
    path, names = table.path, m.names
    extra = GROUND_TARGETS if opensim else ()
    seen: dict[str, int] = {}
    for pos, name in enumerate(names, start=1):
        if name == "":
            fail(path, f"header field {pos} is empty", column="")
        if name in seen:
            fail(path, f"appears twice after the column mapping (fields {seen[name]} and {pos}"
                 f" of the kept columns)", column=name, labels=m.labels)
        seen[name] = pos
    for name in names:
        if name not in COLUMNS and name not in extra:
            fail(path, f"unknown column; expected exactly {', '.join(COLUMNS)} "
                 "(rename other names with a column preset or a columns mapping)", column=name)
    required = list(COLUMNS)
    if ground and "pelvis_tx" in seen:
        required = [c for c in COLUMNS if c not in ("hip_x", "hip_y", "trunk")]
        required += ["pelvis_tx", "pelvis_ty", "pelvis_tilt"]
    for name in required:
        if name not in seen:
            fail(path, "missing column", column=name)


def to_numbers(table: _Table, m: _Mapping) -> tuple[dict[str, np.ndarray], list[int]]:
    """Convert cells to floats with row-precise messages naming the file's own columns; returns
    columns (after the mapping's signs) and line numbers."""
    path, names, signs, keep = table.path, m.names, m.signs, m.keep
    if not table.rows:
        fail(path, "no data rows (only a header)")
    n_fields = len(table.header)
    time_pos = keep[names.index("time")]
    data = np.empty((len(table.rows), len(names)))
    lines = []
    for r, (lineno, cells) in enumerate(table.rows, start=1):
        lines.append(lineno)
        if len(cells) != n_fields:
            fail(path, f"has {len(cells)} fields but the header has {n_fields}",
                 row=r, line=lineno)
        try:
            t = float(cells[time_pos])
        except ValueError:
            t = None
        for j, (name, sign, pos) in enumerate(zip(names, signs, keep)):
            cell = cells[pos]
            where = dict(column=name, row=r, line=lineno, time=t, labels=m.labels)
            if cell == "":
                fail(path, "empty cell (missing value)", **where)
            try:
                value = float(cell)
            except ValueError:
                fail(path, f"{cell!r} is not a number", **where)
            if not math.isfinite(value):
                fail(path, f"value {cell!r} is not finite (NaN or infinite)", **where)
            data[r - 1, j] = sign * value
    if data.shape[0] < 2:
        fail(path, "needs at least 2 data rows", column="time")
    return {name: data[:, j] for j, name in enumerate(names)}, lines



def load_sidecar(path: Path, required: bool) -> dict | None:
    """The JSON side-car ``<stem>.json`` of ``path`` as a dict; None if absent and not ``required``."""
    side = path.with_suffix(".json")
    if not side.exists():
        if required:
            raise RecordingError(
                f"{path}: side-car {side} not found; a .csv recording needs its JSON "
                f"side-car with the metadata ({', '.join(CSV_REQUIRED_META)})")
        return None
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise RecordingError(f"{side}: not valid JSON (line {exc.lineno}, column {exc.colno}: "
                             f"{exc.msg}); side-car of {path}") from None
    if not isinstance(meta, dict):
        raise RecordingError(f"{side}: the side-car must hold a JSON object; side-car of {path}")
    return meta



#: Side-car keys that hold reading options of an OpenSim file (with the type they must have;
#: a ``frame`` text, as the project's CSV side-car has, is a description and stays metadata).
OPENSIM_OPTION_TYPES = {"columns": dict, "preset": str, "frame": dict, "resample_hz": (int, float)}


def sidecar_options(sidecar: Mapping | None) -> dict:
    """The reading options a side-car holds (keys of :data:`OPENSIM_OPTION_TYPES` of that type)."""
    return {k: v for k, v in (sidecar or {}).items()
            if k in OPENSIM_OPTION_TYPES and isinstance(v, OPENSIM_OPTION_TYPES[k])
            and not isinstance(v, bool)}


def opensim_options(sidecar: Mapping | None, columns, preset, frame, resample_hz):
    """Keyword values win over the side-car's ``columns``, ``preset``, ``frame``, ``resample_hz``."""
    side = sidecar_options(sidecar)
    return (columns if columns is not None else side.get("columns"),
            preset if preset is not None else side.get("preset"),
            frame if frame is not None else side.get("frame"),
            resample_hz if resample_hz is not None else side.get("resample_hz"))

