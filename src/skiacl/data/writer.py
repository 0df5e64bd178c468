"""Writing a recording in the project's format: ``name.csv`` and its ``name.json`` side-car."""
from __future__ import annotations

import io
import json
from contextlib import ExitStack
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from skiacl.data.checks import check_rate, check_time
from skiacl.data.format import (ANGLE_CONVENTION_TEXT, COLUMNS, CSV_REQUIRED_META, FORMAT_NAME,
                                FORMAT_VERSION, FRAME_TEXT, UNITS, Recording, RecordingError, fail)
from skiacl.fileio import atomic_path

__all__ = ["write_recording"]

def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"metadata value of type {type(obj).__name__} is not JSON serialisable")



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
            fail(path, "unknown column", column=c)
    for c in COLUMNS:
        if c not in cols:
            fail(path, "missing column", column=c)
    values = frame[list(COLUMNS)].to_numpy(dtype=float)
    lines = list(range(2, values.shape[0] + 2))
    for j, c in enumerate(COLUMNS):
        bad = np.flatnonzero(~np.isfinite(values[:, j]))
        if bad.size:
            i = int(bad[0])
            fail(path, "value is not finite", column=c, row=i + 1, line=lines[i],
                 time=values[i, 0])
    if values.shape[0] < 2:
        fail(path, "needs at least 2 data rows", column="time")
    dt = check_time(path, values[:, 0], lines)

    meta = json.loads(json.dumps(dict(meta), default=_json_default, allow_nan=False))
    meta.pop("opensim_header", None)
    meta.update(format=FORMAT_NAME, format_version=FORMAT_VERSION, units=dict(UNITS),
                frame=FRAME_TEXT, angle_convention=ANGLE_CONVENTION_TEXT)
    meta.setdefault("sampling_rate_hz", 1.0 / dt)
    missing = [k for k in CSV_REQUIRED_META if meta.get(k) is None]
    if missing:
        raise RecordingError(f"{path}: cannot write, missing metadata key(s) "
                             f"{', '.join(map(repr, missing))}")
    check_rate(meta, path, "the metadata", dt)

    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    for row in values:
        buf.write(",".join(f"{v:.9g}" for v in row) + "\n")
    side = path.with_suffix(".json")
    # Both temporary files are written before either is moved into place; the blocks close in
    # reverse order, so the data file replaces its target first, then the side-car.
    with ExitStack() as stack:
        tmp_json = stack.enter_context(atomic_path(side))
        tmp_csv = stack.enter_context(atomic_path(path))
        tmp_csv.write_text(buf.getvalue(), encoding="utf-8", newline="")
        tmp_json.write_text(json.dumps(meta, indent=2, ensure_ascii=False, allow_nan=False) + "\n",
                            encoding="utf-8", newline="")
    return path, side
