"""Recorded landing kinematics: the project's CSV + JSON format, OpenSim ``.mot``/``.sto``, checks.

A recording holds what the reference problem OP_ref tracks: the hip joint centre in the slope
frame and the trunk, hip, knee and ankle angles of both legs, uniformly sampled.

The project's format: ``name.csv`` + ``name.json``
---------------------------------------------------
``name.csv`` is a plain comma-separated table with a header row and exactly these columns (any
order): ``time`` (s), ``hip_x``, ``hip_y`` (m; hip joint centre in the slope frame: x along the
slope, downhill +, y normal to the snow surface, up +, snow at y = 0), ``trunk``, ``hip_r``,
``knee_r``, ``ankle_r``, ``hip_l``, ``knee_l``, ``ankle_l`` (degrees, the paper's reporting
convention: trunk = forward lean of the trunk from the slope normal, + forward; hip = hip
flexion +; knee = knee flexion + ; ankle = dorsiflexion +). The JSON side-car with the same stem
carries the metadata; required keys: ``format`` (= "skiacl-recording"), ``format_version`` (= 1),
``synthetic`` (bool), ``units`` (one per column: "s", "m", and "deg" or "rad" for angles),
``frame``, ``angle_convention`` (text), ``slope_deg``, ``sampling_rate_hz``, ``body_mass_kg``,
``body_height_m`` and ``source``. Synthetic data add ``generator``, ``generator_version``,
``seed``, ``parameters`` and may give ``touchdown_time_s``. Any further keys are kept.

OpenSim motion/storage files
----------------------------
``.mot``/``.sto``: header lines up to ``endheader`` (``key=value``; ``inDegrees=yes|no`` is
required - a header without it, such as the old SIMM style, is refused with the line to add;
``nRows``/``nColumns`` are checked when present), then a tab- (or white-space-) separated table
whose first column is ``time``. Column names are mapped to the recording's by a *preset*
(``preset="gait2392" | "rajagopal2015" | "moco"``, :mod:`skiacl.data.opensim`: names, signs and
sources from the OpenSim model files) and/or ``columns={"hip_flexion_r": "hip_r",
"knee_angle_r": "-knee_r", ...}`` (a leading ``-`` negates, ``None`` drops; entries win over the
preset's; every key must be a column of the file). Columns that no mapping names are dropped and
listed (``log`` and ``meta["dropped_columns"]``). OpenSim's ``pelvis_tx``/``pelvis_ty`` are a
pelvis origin in the horizontal ground frame, not the hip joint centre in the slope frame: files
with them need ``frame={"kind": "ground"}``, the transform of :mod:`skiacl.data.opensim` (rotation
by the slope, pelvis origin -> hip joint centre, trunk = pelvis tilt + lumbar extension), which
is refused otherwise with a message naming the setting; a file whose positions or trunk angle
only make sense in the other frame is refused likewise. With ``inDegrees=no`` the angle columns
are converted from radians. Non-uniform time (Moco's graded meshes) is resampled by linear
interpolation to ``resample_hz`` (default: the file's mean rate), with a note in
``meta["resampled"]`` and the log. The metadata (``slope_deg``, ``body_mass_kg``,
``body_height_m``, ``synthetic``, optionally ``source`` and ``touchdown_time_s``, and the reading
options ``preset``, ``columns``, ``frame``, ``resample_hz``) come from an optional JSON side-car
with the same stem, or from keyword arguments of :func:`load_recording`; without them the file is
rejected. Errors about a mapped column name the file's own column (``column 'knee_angle_r'
(read as -knee_r)``).

Checks (every rejection is a :class:`RecordingError` naming the file, the column and, for data,
the 1-based data row, its line in the file and its time)
--------------------------------------------------------------------------------------------------
* empty file or no data rows; fewer than 2 rows; a row with the wrong number of fields;
* missing, unknown or duplicate column; empty or non-numeric cell; NaN or infinite value;
* time not strictly increasing; time not uniform (CSV; OpenSim files are resampled instead):
  every step must equal the median step within
  a relative tolerance :data:`UNIFORM_TIME_RTOL` (1e-3; far looser than 1e-6 because exports
  round time to a few decimals, e.g. 240 Hz written with 6 decimals has step errors of 2e-4 of the
  step; a dropped or doubled frame is an error of 100 %);
* CSV side-car missing, unreadable, not of this format, or missing required keys; wrong units;
  ``sampling_rate_hz`` not matching the time column (relative 1e-3); ``slope_deg`` not matching
  the model's slope (``environment.slope``) within :data:`SLOPE_TOLERANCE_DEG` (0.05 deg); body
  height outside 1-2.5 m or body mass outside 20-250 kg (catches cm, g or lb);
* angles that look like radians where degrees are declared: a column whose values all satisfy
  ``|x| < 2 pi`` *and* whose peak-to-peak range is below 3 (:data:`RADIANS_MAX_ABS`,
  :data:`RADIANS_MAX_RANGE`). In radians every physiological angle of a landing satisfies both; in
  degrees it would mean a joint held within +-6.3 deg that moves less than 3 deg over the whole
  record, which no joint of a landing does (hips and knees flex by tens of degrees, the trunk leans
  forward by tens of degrees, the ankle stays dorsiflexed near the boot's 13-17 deg forward lean);
* angles that look like degrees where radians are declared (``inDegrees=no``): any |x| > 2 pi;
* angles outside the joints' ranges of motion (model parameters ``joints``, in reporting
  convention: hip flexion -30..160, knee flexion -5..160, ankle -60..60 deg; trunk lean -90..90)
  by more than :data:`ROM_MARGIN_DEG` (5 deg of noise allowance) - the usual sign of a different
  sign convention (e.g. knee flexion recorded negative);
* sampling too coarse for the collocation mesh: with ``mesh_step`` given, the sampling interval
  must not exceed :data:`MESH_SAMPLING_RATIO` (2) mesh steps, i.e. at least one sample per two mesh
  intervals, so that interpolation of the tracked data between samples spans at most two mesh
  intervals (a coarser record would have the mesh track interpolation rather than data);
* too short a record: it must hold ``min_duration_before`` (0.1 s, the perturbation time t1 of
  the Monte Carlo problems) before touchdown and ``required_after`` (0.2 s, for the balanced end
  posture) after it, to within half a sample (:data:`WINDOW_TOLERANCE_SAMPLES`: touchdown and the
  record's ends are known to a sample, e.g. a solve's touchdown interpolated between its nodes).

Touchdown in a recording: ``touchdown_time_s`` of the metadata when given (a provider may know it
from force plates or video), otherwise estimated from the recording itself by the forward
kinematics of :mod:`skiacl.data.kinematics` (segment lengths scaled to the recording's
``body_height_m``, boot and ski geometry from the model parameters): the time of the first sample
at which the lowest point of either rigid ski is at or below the snow (``y <= 1e-6 m``). The
estimate is limited by measurement noise: with 1 deg and 1 cm of noise the lowest ski point has
about 3 cm of noise while it descends 2.5 cm per sample (5 m/s at 200 Hz), so it can be one to three
samples early or late. Both are kept on the :class:`Recording` (``touchdown_time``,
``touchdown_source``, ``touchdown_estimate``); a :class:`RecordingWarning` is issued when they
differ by more than :data:`TOUCHDOWN_AGREEMENT_S` or two samples.
"""
from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd

from skiacl.data.kinematics import (ANGLE_COLUMNS, SkiGeometry, lowest_ski_point,
                                    reporting_to_internal, touchdown_index)

FORMAT_NAME = "skiacl-recording"
FORMAT_VERSION = 1
COLUMNS = ("time", "hip_x", "hip_y") + ANGLE_COLUMNS
UNITS = {"time": "s", "hip_x": "m", "hip_y": "m", **{c: "deg" for c in ANGLE_COLUMNS}}
FRAME_TEXT = "slope: x downhill along the surface, y normal to the surface"
ANGLE_CONVENTION_TEXT = (
    "degrees, sagittal plane, paper's reporting convention: trunk = forward lean of the trunk "
    "from the slope normal (+ forward); hip = hip flexion (+); knee = knee flexion (+); "
    "ankle = ankle dorsiflexion (+); suffix _r/_l = right/left leg. Internal model angles: "
    "th_T = -trunk, q_h = hip, q_k = -knee, q_a = ankle (radians).")
CSV_REQUIRED_META = ("format", "format_version", "synthetic", "units", "frame",
                     "angle_convention", "slope_deg", "sampling_rate_hz", "body_mass_kg",
                     "body_height_m", "source")
ALWAYS_REQUIRED_META = ("synthetic", "slope_deg", "body_mass_kg", "body_height_m")
GROUND_TARGETS_ALL = ("pelvis_tx", "pelvis_ty", "pelvis_tilt", "lumbar_extension")

UNIFORM_TIME_RTOL = 1e-3
SAMPLING_RATE_RTOL = 1e-3
SLOPE_TOLERANCE_DEG = 0.05
RADIANS_MAX_ABS = 2.0 * math.pi
RADIANS_MAX_RANGE = 3.0
ROM_MARGIN_DEG = 5.0
MESH_SAMPLING_RATIO = 2.0
TOUCHDOWN_AGREEMENT_S = 0.02
#: Record length before/after touchdown is checked to within this fraction of the median sample
#: interval: an end within half a sample of the required one is the sample nearest to it.
WINDOW_TOLERANCE_SAMPLES = 0.5
BODY_HEIGHT_RANGE_M = (1.0, 2.5)
BODY_MASS_RANGE_KG = (20.0, 250.0)


class RecordingError(ValueError):
    """A recording file (or its metadata) is rejected; the message says where and why."""


class RecordingWarning(UserWarning):
    """A recording is accepted but something deserves a look."""


@dataclass(frozen=True, eq=False)
class Recording:
    """A validated recording.

    ``time`` (n,) s; ``hip`` (n, 2) m, slope frame; ``angles`` a data frame with the seven angle
    columns in degrees, reporting convention; ``meta`` the metadata (side-car plus keyword
    overrides); ``path`` the data file. ``touchdown_time`` is the touchdown used by the checks,
    ``touchdown_source`` says where it came from ("metadata" or "kinematics") and
    ``touchdown_estimate`` is the forward-kinematics estimate (None if the skis never reach the
    snow).
    """

    time: np.ndarray
    hip: np.ndarray
    angles: pd.DataFrame
    meta: dict
    path: Path
    touchdown_time: float | None = None
    touchdown_source: str | None = None
    touchdown_estimate: float | None = field(default=None)

    @property
    def sampling_interval(self) -> float:
        """Nominal sampling interval (s): duration / (n - 1)."""
        return self.duration / (self.time.size - 1)

    @property
    def sampling_rate(self) -> float:
        """Nominal sampling rate (Hz)."""
        return 1.0 / self.sampling_interval

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.time[-1] - self.time[0])

    def to_frame(self) -> pd.DataFrame:
        """All columns of the file format, in order: time, hip_x, hip_y, seven angles (deg)."""
        frame = pd.DataFrame({"time": self.time, "hip_x": self.hip[:, 0],
                              "hip_y": self.hip[:, 1]})
        for col in ANGLE_COLUMNS:
            frame[col] = self.angles[col].to_numpy()
        return frame

    def model_coordinates(self) -> dict[str, np.ndarray]:
        """The tracked coordinates in the internal model convention.

        Keys: ``hip_x``, ``hip_y`` (m, slope frame) and, in radians, ``th_T`` (trunk, + leaning
        back: ``-radians(trunk)``), ``q_hip_r``, ``q_knee_r`` (flexion negative:
        ``-radians(knee_r)``), ``q_ankle_r``, and the same for ``_l``.
        """
        out = {"hip_x": self.hip[:, 0].copy(), "hip_y": self.hip[:, 1].copy(),
               "th_T": reporting_to_internal("trunk", self.angles["trunk"].to_numpy())}
        for side in ("r", "l"):
            for joint in ("hip", "knee", "ankle"):
                col = f"{joint}_{side}"
                out[f"q_{col}"] = reporting_to_internal(col, self.angles[col].to_numpy())
        return out


# --------------------------------------------------------------------------- parsing helpers

@dataclass
class _Table:
    path: Path
    header: list[str]
    rows: list[tuple[int, list[str]]]      # (line number in the file, cells)


def _where(path: Path, column: str | None = None, row: int | None = None,
           line: int | None = None, time: float | None = None,
           labels: Mapping[str, str] | None = None) -> str:
    """``file: column 'x', data row r (line l, time t s)``; ``labels`` maps a recording column
    to the text naming the file's own column(s) it was read from."""
    parts = []
    if column is not None:
        parts.append(labels[column] if labels and column in labels else f"column '{column}'")
    if row is not None:
        extra = [f"line {line}"] if line is not None else []
        if time is not None and np.isfinite(time):
            extra.append(f"time {time:.6g} s")
        parts.append(f"data row {row}" + (f" ({', '.join(extra)})" if extra else ""))
    return str(path) + (": " + ", ".join(parts) if parts else "")


def _fail(path, msg, **where) -> None:
    raise RecordingError(f"{_where(path, **where)}: {msg}")


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{path}: not a UTF-8 text file ({exc})") from None


def _parse_csv(path: Path) -> _Table:
    text = _read_text(path)
    if not text.strip():
        _fail(path, "file is empty")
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


def _parse_opensim(path: Path) -> tuple[_Table, dict[str, str]]:
    text = _read_text(path)
    if not text.strip():
        _fail(path, "file is empty")
    lines = text.splitlines()
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        _fail(path, "no 'endheader' line: not an OpenSim .mot/.sto file")
    header_keys: dict[str, str] = {}
    for ln in lines[:end]:
        if "=" in ln:
            key, value = ln.split("=", 1)
            header_keys[key.strip()] = value.strip()
    body = [(i + 1, ln) for i, ln in enumerate(lines) if i > end and ln.strip()]
    if not body:
        _fail(path, "no column header after 'endheader'")
    sep = "\t" if "\t" in body[0][1] else None

    def split(text: str) -> list[str]:
        text = text.rstrip()          # trailing tabs of some exporters; ends of lines
        return [c.strip() for c in text.split(sep)] if sep else text.split()

    header = split(body[0][1])
    rows = [(lineno, split(ln)) for lineno, ln in body[1:]]
    return _Table(path, header, rows), header_keys


def _header_value(keys: Mapping[str, str], name: str) -> str | None:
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


def _apply_mapping(table: _Table, columns: Mapping[str, str | None] | None,
                   preset: str | None = None, drop_unmapped: bool = False) -> _Mapping:
    """Rename/negate/drop header names by the preset and the user's ``columns`` (the user's
    entries win). A user key that is not in the file is an error; with ``drop_unmapped`` file
    columns that neither map nor carry a recording name are dropped (listed in ``dropped``)."""
    from skiacl.data.opensim import GROUND_TARGETS, preset_columns
    allowed = COLUMNS + GROUND_TARGETS
    user = dict(columns or {})
    _check_targets(user, allowed, "columns mapping")
    missing = [k for k in user if k not in table.header]
    if missing:
        shown = ", ".join(table.header[:12]) + (", ..." if len(table.header) > 12 else "")
        _fail(table.path, f"columns mapping names {', '.join(map(repr, missing))}, not in the "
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


def _check_columns(table: _Table, m: _Mapping, ground: bool = False, opensim: bool = False) -> None:
    """Empty, duplicate, unknown and missing columns. OpenSim files (``opensim``) may carry the
    ground-frame targets; with ``ground`` they stand in for hip_x, hip_y and trunk (the frame
    transform computes them). The CSV format has exactly the recording's columns."""
    from skiacl.data.opensim import GROUND_TARGETS
    path, names = table.path, m.names
    extra = GROUND_TARGETS if opensim else ()
    seen: dict[str, int] = {}
    for pos, name in enumerate(names, start=1):
        if name == "":
            _fail(path, f"header field {pos} is empty", column="")
        if name in seen:
            _fail(path, f"appears twice after the column mapping (fields {seen[name]} and {pos}"
                  f" of the kept columns)", column=name, labels=m.labels)
        seen[name] = pos
    for name in names:
        if name not in COLUMNS and name not in extra:
            _fail(path, f"unknown column; expected exactly {', '.join(COLUMNS)} "
                  "(rename other names with a column preset or a columns mapping)", column=name)
    required = list(COLUMNS)
    if ground and "pelvis_tx" in seen:
        required = [c for c in COLUMNS if c not in ("hip_x", "hip_y", "trunk")]
        required += ["pelvis_tx", "pelvis_ty", "pelvis_tilt"]
    for name in required:
        if name not in seen:
            _fail(path, "missing column", column=name)


def _to_numbers(table: _Table, m: _Mapping) -> tuple[dict[str, np.ndarray], list[int]]:
    """Convert cells to floats with row-precise messages naming the file's own columns; returns
    columns (after the mapping's signs) and line numbers."""
    path, names, signs, keep = table.path, m.names, m.signs, m.keep
    if not table.rows:
        _fail(path, "no data rows (only a header)")
    n_fields = len(table.header)
    time_pos = keep[names.index("time")]
    data = np.empty((len(table.rows), len(names)))
    lines = []
    for r, (lineno, cells) in enumerate(table.rows, start=1):
        lines.append(lineno)
        if len(cells) != n_fields:
            _fail(path, f"has {len(cells)} fields but the header has {n_fields}",
                  row=r, line=lineno)
        try:
            t = float(cells[time_pos])
        except ValueError:
            t = None
        for j, (name, sign, pos) in enumerate(zip(names, signs, keep)):
            cell = cells[pos]
            where = dict(column=name, row=r, line=lineno, time=t, labels=m.labels)
            if cell == "":
                _fail(path, "empty cell (missing value)", **where)
            try:
                value = float(cell)
            except ValueError:
                _fail(path, f"{cell!r} is not a number", **where)
            if not math.isfinite(value):
                _fail(path, f"value {cell!r} is not finite (NaN or infinite)", **where)
            data[r - 1, j] = sign * value
    if data.shape[0] < 2:
        _fail(path, "needs at least 2 data rows", column="time")
    return {name: data[:, j] for j, name in enumerate(names)}, lines


def _check_increasing(path: Path, time: np.ndarray, lines: list[int]) -> None:
    """Time strictly increasing (RecordingError naming the row otherwise)."""
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        _fail(path, f"time does not increase (previous row has {time[i - 1]:.6g} s)",
              column="time", row=i + 1, line=lines[i], time=time[i])


def _nonuniform_row(time: np.ndarray) -> int | None:
    """Index of the first sample whose step from the previous one differs from the median step
    by more than :data:`UNIFORM_TIME_RTOL` of it; None for uniform time."""
    steps = np.diff(time)
    step = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - step) > UNIFORM_TIME_RTOL * step)
    return int(bad[0]) + 1 if bad.size else None


def _check_time(path: Path, time: np.ndarray, lines: list[int]) -> float:
    """Strictly increasing and uniform; returns the nominal sampling interval."""
    _check_increasing(path, time, lines)
    i = _nonuniform_row(time)
    if i is not None:
        steps = np.diff(time)
        step = float(np.median(steps))
        _fail(path, f"time is not uniformly sampled: step {steps[i - 1]:.6g} s from the "
              f"previous row, the median step is {step:.6g} s (tolerance "
              f"{UNIFORM_TIME_RTOL:g} of the step)",
              column="time", row=i + 1, line=lines[i], time=time[i])
    return float((time[-1] - time[0]) / (time.size - 1))


# --------------------------------------------------------------------------- metadata

def _load_sidecar(path: Path, required: bool) -> dict | None:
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


def _number(meta, key, path, side) -> float:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RecordingError(f"{side}: metadata '{key}' must be a finite number, got {value!r} "
                             f"(recording {path})")
    return float(value)


def _validate_meta(meta: dict, path: Path, side: Path | str, required: tuple[str, ...],
                   params: Mapping) -> None:
    missing = [k for k in required if k not in meta or meta[k] is None]
    if missing:
        raise RecordingError(f"{side}: missing metadata key(s) {', '.join(map(repr, missing))} "
                             f"for recording {path}")
    if "format" in required and meta["format"] != FORMAT_NAME:
        raise RecordingError(f"{side}: metadata 'format' is {meta['format']!r}, expected "
                             f"{FORMAT_NAME!r} (recording {path})")
    if "format_version" in required and meta["format_version"] != FORMAT_VERSION:
        raise RecordingError(f"{side}: metadata 'format_version' {meta['format_version']!r} is "
                             f"not supported (this reader knows {FORMAT_VERSION}); "
                             f"recording {path}")
    if not isinstance(meta["synthetic"], bool):
        raise RecordingError(f"{side}: metadata 'synthetic' must be true or false, got "
                             f"{meta['synthetic']!r} (recording {path})")
    slope = _number(meta, "slope_deg", path, side)
    model_slope = float(params["environment"]["slope"])
    if abs(slope - model_slope) > SLOPE_TOLERANCE_DEG:
        raise RecordingError(f"{side}: metadata 'slope_deg' {slope:g} does not match the model "
                             f"slope {model_slope:g} deg (environment.slope, tolerance "
                             f"{SLOPE_TOLERANCE_DEG:g} deg); recording {path}")
    h = _number(meta, "body_height_m", path, side)
    if not BODY_HEIGHT_RANGE_M[0] <= h <= BODY_HEIGHT_RANGE_M[1]:
        raise RecordingError(f"{side}: metadata 'body_height_m' {h:g} is outside "
                             f"{BODY_HEIGHT_RANGE_M[0]:g}-{BODY_HEIGHT_RANGE_M[1]:g} m "
                             f"(metres expected); recording {path}")
    m = _number(meta, "body_mass_kg", path, side)
    if not BODY_MASS_RANGE_KG[0] <= m <= BODY_MASS_RANGE_KG[1]:
        raise RecordingError(f"{side}: metadata 'body_mass_kg' {m:g} is outside "
                             f"{BODY_MASS_RANGE_KG[0]:g}-{BODY_MASS_RANGE_KG[1]:g} kg; "
                             f"recording {path}")
    if "sampling_rate_hz" in meta and meta["sampling_rate_hz"] is not None:
        _number(meta, "sampling_rate_hz", path, side)
    if meta.get("touchdown_time_s") is not None:
        _number(meta, "touchdown_time_s", path, side)


def _check_units(meta: dict, path: Path, side: Path) -> dict[str, str]:
    units = meta["units"]
    if not isinstance(units, dict):
        raise RecordingError(f"{side}: metadata 'units' must map each column to its unit "
                             f"(recording {path})")
    out = {}
    for col in COLUMNS:
        unit = units.get(col)
        allowed = ("deg", "rad") if col in ANGLE_COLUMNS else (UNITS[col],)
        if unit not in allowed:
            raise RecordingError(
                f"{side}: column '{col}': unit {unit!r} in metadata 'units'; expected "
                f"{' or '.join(map(repr, allowed))} (recording {path})")
        out[col] = unit
    return out


def _check_rate(meta: dict, path: Path, side, dt: float) -> None:
    rate = meta.get("sampling_rate_hz")
    if rate is None:
        return
    if abs(float(rate) * dt - 1.0) > SAMPLING_RATE_RTOL:
        _fail(path, f"the time step {dt:.6g} s ({1.0 / dt:.6g} Hz) does not match "
              f"sampling_rate_hz {float(rate):g} in {side}", column="time")


# --------------------------------------------------------------------------- data checks

def _rom_limits(params: Mapping) -> dict[str, tuple[float, float]]:
    j = params["joints"]
    return {"trunk": (-90.0, 90.0),
            "hip": (float(j["hip_min"]), float(j["hip_max"])),
            # gait2d knee angle is flexion negative; reporting knee flexion = -q_k
            "knee": (-float(j["knee_max"]), -float(j["knee_min"])),
            "ankle": (float(j["ankle_min"]), float(j["ankle_max"]))}


def _check_radians(path: Path, cols: dict[str, np.ndarray], declared_deg: dict[str, bool],
                   time: np.ndarray, lines: list[int], labels: Mapping[str, str] | None = None,
                   how_to_fix: str = "units 'rad' in the side-car") -> None:
    """Angles that look like radians where degrees are declared (module docstring's rule)."""
    for col, is_deg in declared_deg.items():
        # only the seven recording angles: a ground-frame angle such as lumbar_extension may
        # legitimately stay within a few degrees over a landing
        if not is_deg or col not in cols or col not in ANGLE_COLUMNS:
            continue
        x = cols[col]
        peak = float(np.max(np.abs(x)))
        span = float(np.ptp(x))
        if peak < RADIANS_MAX_ABS and span < RADIANS_MAX_RANGE:
            i = int(np.argmax(np.abs(x)))
            _fail(path, f"values look like radians although degrees are declared: all "
                  f"|x| <= {peak:.3g} (largest at this row) and the range over the record is "
                  f"{span:.3g}, while a landing moves each joint by tens of degrees (rule: "
                  f"max|x| < 2 pi and range < 3). Convert to degrees, or declare radians "
                  f"({how_to_fix})", column=col, row=i + 1, line=lines[i], time=time[i],
                  labels=labels)


def _check_degrees(path: Path, cols: dict[str, np.ndarray], declared_rad: dict[str, bool],
                   time: np.ndarray, lines: list[int], labels: Mapping[str, str] | None,
                   how_to_fix: str) -> None:
    """Angles that look like degrees where radians are declared: |x| > 2 pi (more than a full
    turn) is no joint angle in radians, while landing angles in degrees exceed it."""
    for col, is_rad in declared_rad.items():
        if not is_rad or col not in cols:
            continue
        x = cols[col]
        i = int(np.argmax(np.abs(x)))
        if abs(float(x[i])) > RADIANS_MAX_ABS:
            _fail(path, f"value {x[i]:.6g} looks like degrees although radians are declared: "
                  f"|x| > 2 pi rad (a full turn) is no joint angle in radians. Declare degrees "
                  f"({how_to_fix}) or convert the column to radians", column=col, row=i + 1,
                  line=lines[i], time=time[i], labels=labels)


def _check_rom(path: Path, cols: dict[str, np.ndarray], time: np.ndarray, lines: list[int],
               params: Mapping, labels: Mapping[str, str] | None = None) -> None:
    limits = _rom_limits(params)
    for col in ANGLE_COLUMNS:
        lo, hi = limits[col.split("_")[0]]
        x = cols[col]
        bad = np.flatnonzero((x < lo - ROM_MARGIN_DEG) | (x > hi + ROM_MARGIN_DEG))
        if bad.size:
            i = int(bad[0])
            _fail(path, f"{x[i]:.6g} deg is outside the range of motion {lo:g}..{hi:g} deg "
                  f"(+-{ROM_MARGIN_DEG:g} allowed); check the sign convention: trunk forward "
                  "lean +, hip flexion +, knee flexion +, ankle dorsiflexion + (a column preset "
                  "or a '-name' entry of the columns mapping negates a column)",
                  column=col, row=i + 1, line=lines[i], time=time[i], labels=labels)


def _check_mesh(path: Path, dt: float, mesh_step: float | None, lines) -> None:
    if mesh_step is None:
        return
    if not mesh_step > 0:
        raise ValueError(f"mesh_step must be positive, got {mesh_step!r}")
    if dt > MESH_SAMPLING_RATIO * mesh_step * (1.0 + 1e-9):
        _fail(path, f"sampling interval {dt:.6g} s ({1.0 / dt:.4g} Hz) is too coarse for the "
              f"mesh step {mesh_step:.6g} s: it may be at most {MESH_SAMPLING_RATIO:g} mesh "
              f"steps ({MESH_SAMPLING_RATIO * mesh_step:.6g} s); use a coarser mesh or a finer "
              "recording", column="time", row=2, line=lines[1])


def window_tolerance(time: np.ndarray) -> float:
    """How far (s) a record may fall short of a required window before or after touchdown:
    :data:`WINDOW_TOLERANCE_SAMPLES` of its median sample interval."""
    time = np.asarray(time, float)
    return WINDOW_TOLERANCE_SAMPLES * float(np.median(np.diff(time))) if time.size > 1 else 0.0


def _touchdown(path: Path, time, hip, cols, meta, params, lines, dt,
               min_before: float, after: float) -> tuple[float, str, float | None]:
    geom = SkiGeometry.from_params(params, float(meta["body_height_m"]))
    low = lowest_ski_point(hip, {c: cols[c] for c in ANGLE_COLUMNS}, geom)
    idx = touchdown_index(low)
    estimate = float(time[idx]) if idx is not None else None
    t_meta = meta.get("touchdown_time_s")
    if t_meta is not None:
        t_td, source = float(t_meta), "metadata"
        if not time[0] <= t_td <= time[-1]:
            _fail(path, f"touchdown_time_s {t_td:g} s of the metadata lies outside the record "
                  f"({time[0]:g}..{time[-1]:g} s)", column="time")
        if estimate is not None and abs(estimate - t_td) > max(TOUCHDOWN_AGREEMENT_S, 2 * dt):
            warnings.warn(f"{path}: touchdown_time_s {t_td:g} s of the metadata and the "
                          f"kinematic estimate {estimate:g} s (first sample with a ski on the "
                          "snow) differ; the metadata value is used", RecordingWarning,
                          stacklevel=3)
    else:
        if idx is None:
            i = int(np.argmin(low))
            _fail(path, f"the skis never reach the snow: the lowest ski point from the "
                  f"forward kinematics stays above y = 0 (lowest {low[i]:.3g} m at this row), "
                  "so touchdown cannot be found; check hip_y and the angles, or give "
                  "touchdown_time_s in the metadata", column="hip_y", row=i + 1, line=lines[i],
                  time=time[i])
        t_td, source = estimate, "kinematics"
    # Touchdown and the record's ends are known to a sample only (a solve's touchdown lies between
    # its nodes), so the record must cover the window to within half a sample, not exactly.
    eps = window_tolerance(time)
    i_td = int(np.argmin(np.abs(time - t_td)))
    how = ("from the metadata" if source == "metadata"
           else "estimated from the kinematics")
    if t_td - time[0] < min_before - eps:
        _fail(path, f"record too short before touchdown: it starts at {time[0]:.6g} s and "
              f"touchdown ({how}) is at {t_td:.6g} s (data row {i_td + 1}), only "
              f"{t_td - time[0]:.6g} s; min_duration_before = {min_before:g} s is needed",
              column="time", row=1, line=lines[0], time=time[0])
    if time[-1] - t_td < after - eps:
        n = time.size
        _fail(path, f"record too short after touchdown: it ends at {time[-1]:.6g} s and "
              f"touchdown ({how}) is at {t_td:.6g} s (data row {i_td + 1}), only "
              f"{time[-1] - t_td:.6g} s; required_after = {after:g} s is needed",
              column="time", row=n, line=lines[-1], time=time[-1])
    return t_td, source, estimate


# --------------------------------------------------------------------------- public API

IN_DEGREES_HINT = ("add a line 'inDegrees=yes' (angles in degrees, as OpenSim's IK writes) or "
                   "'inDegrees=no' (radians, as Moco writes) to the header, before 'endheader'")
#: A slope-frame hip path whose fitted dy/dx is within this of -tan(slope) descends with the
#: horizontal, as a ground-frame path does (slope frame: about 0 on the snow, -0.2 in flight).
GROUND_PATH_TOLERANCE = 0.12
#: Median ski angle (deg) within this of -+slope: the skis lie along a horizontal surface tilted
#: by the slope, i.e. the trunk angle is in another frame than the one declared.
SKI_FRAME_TOLERANCE_DEG = 8.0
HIP_HEIGHT_RANGE_M = (0.0, 2.5)


#: Side-car keys that hold reading options of an OpenSim file (with the type they must have;
#: a ``frame`` text, as the project's CSV side-car has, is a description and stays metadata).
OPENSIM_OPTION_TYPES = {"columns": dict, "preset": str, "frame": dict, "resample_hz": (int, float)}


def _sidecar_options(sidecar: Mapping | None) -> dict:
    """The reading options a side-car holds (keys of :data:`OPENSIM_OPTION_TYPES` of that type)."""
    return {k: v for k, v in (sidecar or {}).items()
            if k in OPENSIM_OPTION_TYPES and isinstance(v, OPENSIM_OPTION_TYPES[k])
            and not isinstance(v, bool)}


def _opensim_options(sidecar: Mapping | None, columns, preset, frame, resample_hz):
    """Keyword values win over the side-car's ``columns``, ``preset``, ``frame``, ``resample_hz``."""
    side = _sidecar_options(sidecar)
    return (columns if columns is not None else side.get("columns"),
            preset if preset is not None else side.get("preset"),
            frame if frame is not None else side.get("frame"),
            resample_hz if resample_hz is not None else side.get("resample_hz"))


def _frame_problems(path: Path, time, hip, cols, params, body_height: float, slope: float,
                    kind: str, labels) -> None:
    """Positions or trunk angles that only make sense in another frame (RecordingError naming
    the setting recording.frame)."""
    from skiacl.data.kinematics import leg_points
    other = "ground" if kind == "slope" else "slope"
    setting = (f"recording.frame.kind: {other} (in a side-car: \"frame\": {{\"kind\": "
               f"\"{other}\"}}); now {kind}")
    tan_a = math.tan(math.radians(slope))
    if np.ptp(hip[:, 0]) > 0.5:
        dydx = float(np.polyfit(hip[:, 0], hip[:, 1], 1)[0])
        if abs(dydx + tan_a) < GROUND_PATH_TOLERANCE and abs(dydx) > 0.3:
            _fail(path, f"the hip falls {-dydx:.3g} m per m along x, as a path in a horizontal "
                  f"frame does on a {slope:g} deg slope (tan = {tan_a:.3g}); in the slope frame "
                  f"it stays near the snow's height. The positions look like OpenSim's ground "
                  f"frame: set {setting}", column="hip_y", labels=labels)
    y = float(np.median(hip[:, 1]))
    if not HIP_HEIGHT_RANGE_M[0] < y < HIP_HEIGHT_RANGE_M[1]:
        _fail(path, f"median hip height {y:.3g} m above the snow is outside "
              f"{HIP_HEIGHT_RANGE_M[0]:g}..{HIP_HEIGHT_RANGE_M[1]:g} m: the positions are in "
              f"another frame or origin; check recording.frame (kind, origin_m)",
              column="hip_y", labels=labels)
    geom = SkiGeometry.from_params(params, body_height)
    ski = np.degrees(leg_points(hip, cols["trunk"], cols["hip_r"], cols["knee_r"], cols["ankle_r"],
                                geom)["th3"])
    med = float(np.median(ski))
    for sign, frame in ((-1.0, "ground"), (1.0, "slope")):
        if frame == kind:
            continue
        if abs(med - sign * slope) < SKI_FRAME_TOLERANCE_DEG and abs(med) > slope / 2:
            _fail(path, f"with this trunk angle the right ski points {med:+.3g} deg from the snow "
                  f"surface (median over the record), about the slope angle {slope:g} deg: "
                  f"the trunk angle looks like it is given in the {frame} frame; set {setting}",
                  column="trunk", labels=labels)


def load_recording(path, *, min_duration_before: float = 0.1, required_after: float = 0.2,
                   mesh_step: float | None = None,
                   columns: Mapping[str, str | None] | None = None,
                   preset: str | None = None, frame: Mapping | None = None,
                   resample_hz: float | None = None, log: Callable[[str], None] | None = None,
                   params: Mapping | None = None, **meta_overrides: Any) -> Recording:
    """Load and validate a recording (``.csv`` + ``.json`` side-car, or ``.mot``/``.sto``).

    ``min_duration_before``/``required_after`` (s): time the record must hold before and after
    touchdown. ``mesh_step`` (s): the collocation mesh step; the sampling interval may be at most
    twice it. ``columns`` renames (``"-name"`` negates, ``None`` drops) columns of the file; every
    key must be a column of the file. ``preset`` (``gait2392``, ``rajagopal2015``, ``moco``, see
    :mod:`skiacl.data.opensim`) supplies a column map for OpenSim files, ``columns`` entries win
    over it. ``frame``: ``{"kind": "slope"|"ground", "slope_deg", "origin_m", "hip_offset_m"}``,
    the frame transform. ``resample_hz`` (Hz): rate onto which an OpenSim file with non-uniform
    time is resampled (None: its mean rate). For ``.mot``/``.sto`` the side-car may give
    ``columns``, ``preset``, ``frame`` and ``resample_hz`` too (keywords win); columns that no
    mapping names are dropped and listed through ``log`` and in ``meta["dropped_columns"]``.
    ``params``: model parameters (default ``skiacl.config.load_model_params()``), for the slope,
    the ranges of motion and the ski geometry. Other keyword arguments supply or override metadata
    keys (e.g. ``slope_deg=27.8, body_mass_kg=85, body_height_m=1.82, synthetic=False`` for a
    ``.mot`` without side-car). Raises :class:`RecordingError` on any defect (see module doc).
    """
    from skiacl.data.opensim import (GROUND_ANGLE_TARGETS, PRESETS, FrameSettings,
                                     ground_to_slope, hip_offset_for, resample_uniform)
    path = Path(path)
    say = log or (lambda msg: logging.getLogger("skiacl.data").info(msg))
    if min_duration_before < 0 or required_after < 0:
        raise ValueError("min_duration_before and required_after must be >= 0")
    if params is None:
        from skiacl.config import load_model_params
        params = load_model_params()
    if not path.exists():
        raise FileNotFoundError(f"{path}: recording not found")
    suffix = path.suffix.lower()
    side = path.with_suffix(".json")
    opensim = suffix in (".mot", ".sto")
    notes: dict[str, Any] = {}
    if suffix == ".csv":
        if preset is not None or (frame and FrameSettings.from_mapping(frame).kind != "slope"):
            raise RecordingError(f"{path}: column presets and the frame transform are for OpenSim "
                                 ".mot/.sto files; the CSV format is in the slope frame with the "
                                 "recording's own column names")
        table = _parse_csv(path)
        sidecar = _load_sidecar(path, required=True)
        meta = {**sidecar, **meta_overrides}
        _validate_meta(meta, path, side, CSV_REQUIRED_META, params)
        units = _check_units(meta, path, side)
        declared_deg = {c: units[c] == "deg" for c in ANGLE_COLUMNS}
        to_deg = {c: units[c] == "rad" for c in ANGLE_COLUMNS}
        fix = f"units 'rad' in the side-car {side.name}"
        fset = FrameSettings()
    elif opensim:
        table, header_keys = _parse_opensim(path)
        in_deg = _header_value(header_keys, "inDegrees")
        if in_deg is None:
            _fail(path, f"the header has no 'inDegrees' line, so the angle unit is unknown "
                  f"(old SIMM-style headers lack it); {IN_DEGREES_HINT}")
        if in_deg.strip().lower() not in ("yes", "no"):
            _fail(path, f"header key 'inDegrees' must be 'yes' or 'no' (found {in_deg!r}); "
                  f"{IN_DEGREES_HINT}")
        in_deg = in_deg.strip().lower() == "yes"
        for key, expected in (("nColumns", len(table.header)), ("nRows", len(table.rows))):
            value = _header_value(header_keys, key)
            if value is not None:
                try:
                    ok = int(value) == expected
                except ValueError:
                    ok = False
                if not ok:
                    _fail(path, f"header {key}={value} but the table has {expected}")
        sidecar = _load_sidecar(path, required=False)
        columns, preset, frame, resample_hz = _opensim_options(sidecar, columns, preset, frame,
                                                               resample_hz)
        if preset is not None and preset not in PRESETS:
            raise RecordingError(f"{path}: unknown column preset {preset!r}; expected one of "
                                 f"{', '.join(PRESETS)}")
        try:
            fset = FrameSettings.from_mapping(frame)
        except ValueError as exc:
            raise RecordingError(f"{path}: {exc}") from None
        options = _sidecar_options(sidecar)
        meta = {k: v for k, v in (sidecar or {}).items() if k not in options}
        meta.update(meta_overrides)
        src = side if sidecar is not None else "keyword arguments"
        if sidecar is None and any(k not in meta for k in ALWAYS_REQUIRED_META):
            missing = [k for k in ALWAYS_REQUIRED_META if k not in meta]
            raise RecordingError(
                f"{path}: no side-car {side.name} and missing metadata "
                f"{', '.join(map(repr, missing))}; give them in a JSON side-car {side.name} "
                "next to the file (keys synthetic, slope_deg, body_mass_kg, body_height_m)")
        _validate_meta(meta, path, src, ALWAYS_REQUIRED_META, params)
        meta.setdefault("source", f"OpenSim motion file {path.name}")
        meta["units"] = dict(UNITS)
        meta["opensim_header"] = dict(header_keys)
        fix = f"inDegrees={'no' if in_deg else 'yes'} in the header of {path.name}"
        declared_deg = {c: in_deg for c in ANGLE_COLUMNS + GROUND_ANGLE_TARGETS}
        to_deg = {c: not in_deg for c in ANGLE_COLUMNS + GROUND_ANGLE_TARGETS}
        side = src
    else:
        raise RecordingError(f"{path}: unsupported file type {path.suffix!r} "
                             "(expected .csv with a .json side-car, .mot or .sto)")

    try:
        m = _apply_mapping(table, columns, preset if opensim else None, drop_unmapped=opensim)
    except ValueError as exc:
        raise RecordingError(f"{path}: {exc}") from None
    ground_cols = [c for c in m.names if c in ("pelvis_tx", "pelvis_ty", "pelvis_tilt")]
    if (opensim and ground_cols and fset.kind != "ground"
            and all(c in m.names for c in ("hip_x", "hip_y", "trunk"))):
        # slope-frame columns are there: the file's extra OpenSim pelvis columns are not needed
        for c in GROUND_TARGETS_ALL:
            if c in m.names:
                k = m.names.index(c)
                m.dropped.append(table.header[m.keep[k]])
                del m.names[k], m.signs[k], m.keep[k]
    if m.dropped:
        say(f"{path.name}: {len(m.dropped)} column(s) not used (no mapping names them): "
            + ", ".join(m.dropped))
        notes["dropped_columns"] = list(m.dropped)
    ground_cols = [c for c in m.names if c in ("pelvis_tx", "pelvis_ty", "pelvis_tilt")]
    if opensim and ground_cols and fset.kind != "ground":
        i = m.names.index(ground_cols[0])
        _fail(path, f"{table.header[m.keep[i]]!r} is a pelvis coordinate in OpenSim's horizontal "
              "ground frame, not the hip joint centre in the slope frame: set "
              "recording.frame.kind: ground (the frame transform; in a side-car "
              "\"frame\": {\"kind\": \"ground\"}), or map hip_x, hip_y and trunk yourself")
    _check_columns(table, m, ground=fset.kind == "ground", opensim=opensim)
    cols, lines = _to_numbers(table, m)
    labels = m.labels
    time = cols["time"]
    if opensim:
        _check_increasing(path, time, lines)
        i = _nonuniform_row(time)
        if i is not None:
            steps = np.diff(time)
            rate = float(resample_hz) if resample_hz else (time.size - 1) / float(time[-1] - time[0])
            orig_time, orig_lines = time, lines
            time, cols = resample_uniform(time, cols, rate)
            cols["time"] = time
            idx = np.clip(np.searchsorted(orig_time, time), 0, orig_time.size - 1)
            lines = [orig_lines[int(k)] for k in idx]
            text = (f"non-uniform time (steps {steps.min():.6g}..{steps.max():.6g} s, first "
                    f"irregular step at data row {i + 1}, line {orig_lines[i]}) resampled to "
                    f"{rate:.6g} Hz by linear interpolation: {orig_time.size} -> {time.size} "
                    f"samples" + (" (recording.resample_hz)" if resample_hz else
                                  " (the file's mean rate; set recording.resample_hz to choose)"))
            say(f"{path.name}: {text}")
            notes["resampled"] = {"note": text, "rate_hz": rate, "method": "linear interpolation",
                                  "original_samples": int(orig_time.size)}
            meta.pop("sampling_rate_hz", None)
    dt = _check_time(path, time, lines)
    _check_rate(meta, path, side, dt)
    angle_cols = [c for c in cols if c in ANGLE_COLUMNS or c in GROUND_ANGLE_TARGETS]
    _check_radians(path, cols, {c: declared_deg.get(c, declared_deg.get("trunk", True))
                                for c in angle_cols}, time, lines, labels, fix)
    if opensim:
        _check_degrees(path, cols, {c: not declared_deg["trunk"] for c in angle_cols}, time,
                       lines, labels, fix)
    for c in angle_cols:
        if to_deg.get(c, to_deg["trunk"]):
            cols[c] = np.degrees(cols[c])
    model_slope = float(params["environment"]["slope"])
    if fset.kind == "ground":
        slope = model_slope if fset.slope_deg is None else fset.slope_deg
        offset = fset.hip_offset_m
        if offset is None and "pelvis_tx" in cols:
            if preset is None:
                raise RecordingError(f"{path}: the frame transform needs the hip joint centre in "
                                     "the pelvis frame: set recording.frame.hip_offset_m [x, y] "
                                     "(m) or a column preset")
            offset = hip_offset_for(preset, table.header)
        derived = ground_to_slope(cols, slope, fset.origin_m, offset)
        src_names = {t: table.header[k] for t, k in zip(m.names, m.keep)}
        if "pelvis_tx" in cols:
            lum = f" + '{src_names['lumbar_extension']}'" if "lumbar_extension" in cols else ""
            trunk_from = f"'{src_names['pelvis_tilt']}'{lum}"
            pos_from = f"'{src_names['pelvis_tx']}', '{src_names['pelvis_ty']}', '{src_names['pelvis_tilt']}'"
        else:
            trunk_from = f"'{src_names['trunk']}'"
            pos_from = f"'{src_names['hip_x']}', '{src_names['hip_y']}'"
        how = "after the frame transform recording.frame"
        labels = dict(labels)
        labels["trunk"] = f"column(s) {trunk_from} (trunk {how})"
        labels["hip_x"] = f"columns {pos_from} (hip_x {how})"
        labels["hip_y"] = f"columns {pos_from} (hip_y {how})"
        if "lumbar_extension" in cols:
            for sd in ("r", "l"):
                labels[f"hip_{sd}"] = (f"column '{src_names[f'hip_{sd}']}' - "
                                       f"'{src_names['lumbar_extension']}' (hip_{sd} {how})")
        for c in GROUND_TARGETS_ALL:
            cols.pop(c, None)
        cols.update(derived)
        notes["frame_transform"] = {**fset.as_dict(), "slope_deg": slope,
                                    "hip_offset_m": None if offset is None else list(offset),
                                    "trunk_from": trunk_from}
        say(f"{path.name}: frame transform from OpenSim's ground frame to the slope frame "
            f"(slope {slope:g} deg, origin {list(fset.origin_m)} m"
            + (f", hip offset {list(offset)} m" if offset is not None else "") + ")")
    hip = np.column_stack([cols["hip_x"], cols["hip_y"]])
    if opensim:
        _frame_problems(path, time, hip, cols, params, float(meta["body_height_m"]),
                        model_slope if fset.slope_deg is None else fset.slope_deg, fset.kind, labels)
    _check_rom(path, cols, time, lines, params, labels)
    _check_mesh(path, dt, mesh_step, lines)
    t_td, source, estimate = _touchdown(path, time, hip, cols, meta, params, lines, dt,
                                        min_duration_before, required_after)
    meta.setdefault("sampling_rate_hz", 1.0 / dt)
    meta.update(notes)
    if opensim and (preset or columns):
        meta["column_map"] = {"preset": preset, "columns": dict(columns or {})}
    angles = pd.DataFrame({c: cols[c] for c in ANGLE_COLUMNS})
    return Recording(time=time, hip=hip, angles=angles, meta=meta, path=path,
                     touchdown_time=t_td, touchdown_source=source, touchdown_estimate=estimate)


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"metadata value of type {type(obj).__name__} is not JSON serialisable")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, text: str) -> str:
    """Write to a temporary file in the target's directory; the caller os.replace()s it."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp creates 0600; give the usual mode
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


def write_recording(rec_or_frame, meta: Mapping | None, path) -> tuple[Path, Path]:
    """Write ``name.csv`` and its side-car ``name.json`` (returns both paths).

    ``rec_or_frame`` is a :class:`Recording` or a data frame with the ten columns (angles in
    degrees, reporting convention); ``meta`` the metadata (``None``: the recording's own). The
    format keys (``format``, ``format_version``, ``units``, ``frame``, ``angle_convention``) are
    set by the writer, ``sampling_rate_hz`` is filled in from the time column when absent;
    ``synthetic``, ``slope_deg``, ``body_mass_kg``, ``body_height_m`` and ``source`` must be
    given. Values are written with 9 significant digits. Each file is written to a temporary name
    in the same directory and moved into place with ``os.replace`` (the data file first), so a
    reader never sees a partly written file.
    """
    path = Path(path)
    if path.suffix.lower() != ".csv":
        raise ValueError(f"{path}: write_recording writes .csv (+ .json side-car)")
    if isinstance(rec_or_frame, Recording):
        frame = rec_or_frame.to_frame()
        meta = rec_or_frame.meta if meta is None else meta
    else:
        frame = pd.DataFrame(rec_or_frame)
    if meta is None:
        raise ValueError("write_recording needs metadata for a data frame")
    cols = [str(c) for c in frame.columns]
    for c in cols:
        if c not in COLUMNS:
            _fail(path, "unknown column", column=c)
    for c in COLUMNS:
        if c not in cols:
            _fail(path, "missing column", column=c)
    values = frame[list(COLUMNS)].to_numpy(dtype=float)
    lines = list(range(2, values.shape[0] + 2))
    for j, c in enumerate(COLUMNS):
        bad = np.flatnonzero(~np.isfinite(values[:, j]))
        if bad.size:
            i = int(bad[0])
            _fail(path, "value is not finite", column=c, row=i + 1, line=lines[i],
                  time=values[i, 0])
    if values.shape[0] < 2:
        _fail(path, "needs at least 2 data rows", column="time")
    dt = _check_time(path, values[:, 0], lines)

    meta = json.loads(json.dumps(dict(meta), default=_json_default, allow_nan=False))
    meta.pop("opensim_header", None)
    meta.update(format=FORMAT_NAME, format_version=FORMAT_VERSION, units=dict(UNITS),
                frame=FRAME_TEXT, angle_convention=ANGLE_CONVENTION_TEXT)
    meta.setdefault("sampling_rate_hz", 1.0 / dt)
    missing = [k for k in CSV_REQUIRED_META if meta.get(k) is None]
    if missing:
        raise RecordingError(f"{path}: cannot write, missing metadata key(s) "
                             f"{', '.join(map(repr, missing))}")
    _check_rate(meta, path, "the metadata", dt)

    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    for row in values:
        buf.write(",".join(f"{v:.9g}" for v in row) + "\n")
    side = path.with_suffix(".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_csv = _atomic_write(path, buf.getvalue())
    try:
        tmp_json = _atomic_write(side, json.dumps(meta, indent=2, ensure_ascii=False,
                                                  allow_nan=False) + "\n")
    except BaseException:
        os.unlink(tmp_csv)
        raise
    os.replace(tmp_csv, path)
    os.replace(tmp_json, side)
    return path, side
