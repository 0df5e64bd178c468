"""Loading a recording: :func:`load_recording` reads a ``.csv`` (+ ``.json`` side-car) or an OpenSim
``.mot``/``.sto`` file, maps its columns, applies the checks and finds touchdown
(docs/recording-format.md).
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd

from skiacl.config import load_model_params
from skiacl.data.checks import (check_degrees, check_increasing, check_mesh, check_radians,
                                check_rate, check_rom, check_time, check_units, frame_problems,
                                nonuniform_row, validate_meta)
from skiacl.data.format import (ALWAYS_REQUIRED_META, CSV_REQUIRED_META, GROUND_TARGETS_ALL, UNITS,
                                Recording, RecordingError, fail)
from skiacl.data.kinematics import ANGLE_COLUMNS
from skiacl.data.opensim import (GROUND_ANGLE_TARGETS, PRESETS, FrameSettings, ground_to_slope,
                                 hip_offset_for, resample_uniform)
from skiacl.data.readers import (apply_mapping, check_columns, header_value, load_sidecar,
                                 opensim_options, parse_csv, parse_opensim, sidecar_options,
                                 to_numbers)
from skiacl.data.touchdown import find_touchdown

__all__ = ["load_recording", "IN_DEGREES_HINT"]

IN_DEGREES_HINT = ("add a line 'inDegrees=yes' (angles in degrees, as OpenSim's IK writes) or "
                   "'inDegrees=no' (radians, as Moco writes) to the header, before 'endheader'")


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
    ``.mot`` without side-car). Raises :class:`RecordingError` on any defect (see
    docs/recording-format.md).
    """
    path = Path(path)
    say = log or (lambda msg: logging.getLogger("skiacl.data").info(msg))
    if min_duration_before < 0 or required_after < 0:
        raise ValueError("min_duration_before and required_after must be >= 0")
    if params is None:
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
        table = parse_csv(path)
        sidecar = load_sidecar(path, required=True)
        meta = {**sidecar, **meta_overrides}
        validate_meta(meta, path, side, CSV_REQUIRED_META, params)
        units = check_units(meta, path, side)
        declared_deg = {c: units[c] == "deg" for c in ANGLE_COLUMNS}
        to_deg = {c: units[c] == "rad" for c in ANGLE_COLUMNS}
        fix = f"units 'rad' in the side-car {side.name}"
        fset = FrameSettings()
    elif opensim:
        table, header_keys = parse_opensim(path)
        in_deg = header_value(header_keys, "inDegrees")
        if in_deg is None:
            fail(path, f"the header has no 'inDegrees' line, so the angle unit is unknown "
                 f"(old SIMM-style headers lack it); {IN_DEGREES_HINT}")
        if in_deg.strip().lower() not in ("yes", "no"):
            fail(path, f"header key 'inDegrees' must be 'yes' or 'no' (found {in_deg!r}); "
                 f"{IN_DEGREES_HINT}")
        in_deg = in_deg.strip().lower() == "yes"
        for key, expected in (("nColumns", len(table.header)), ("nRows", len(table.rows))):
            value = header_value(header_keys, key)
            if value is not None:
                try:
                    ok = int(value) == expected
                except ValueError:
                    ok = False
                if not ok:
                    fail(path, f"header {key}={value} but the table has {expected}")
        sidecar = load_sidecar(path, required=False)
        columns, preset, frame, resample_hz = opensim_options(sidecar, columns, preset, frame,
                                                              resample_hz)
        if preset is not None and preset not in PRESETS:
            raise RecordingError(f"{path}: unknown column preset {preset!r}; expected one of "
                                 f"{', '.join(PRESETS)}")
        try:
            fset = FrameSettings.from_mapping(frame)
        except ValueError as exc:
            raise RecordingError(f"{path}: {exc}") from None
        options = sidecar_options(sidecar)
        meta = {k: v for k, v in (sidecar or {}).items() if k not in options}
        meta.update(meta_overrides)
        src = side if sidecar is not None else "keyword arguments"
        if sidecar is None and any(k not in meta for k in ALWAYS_REQUIRED_META):
            missing = [k for k in ALWAYS_REQUIRED_META if k not in meta]
            raise RecordingError(
                f"{path}: no side-car {side.name} and missing metadata "
                f"{', '.join(map(repr, missing))}; give them in a JSON side-car {side.name} "
                "next to the file (keys synthetic, slope_deg, body_mass_kg, body_height_m)")
        validate_meta(meta, path, src, ALWAYS_REQUIRED_META, params)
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
        m = apply_mapping(table, columns, preset if opensim else None, drop_unmapped=opensim)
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
        fail(path, f"{table.header[m.keep[i]]!r} is a pelvis coordinate in OpenSim's horizontal "
             "ground frame, not the hip joint centre in the slope frame: set "
             "recording.frame.kind: ground (the frame transform; in a side-car "
             "\"frame\": {\"kind\": \"ground\"}), or map hip_x, hip_y and trunk yourself")
    check_columns(table, m, ground=fset.kind == "ground", opensim=opensim)
    cols, lines = to_numbers(table, m)
    labels = m.labels
    time = cols["time"]
    if opensim:
        check_increasing(path, time, lines)
        i = nonuniform_row(time)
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
    dt = check_time(path, time, lines)
    check_rate(meta, path, side, dt)
    angle_cols = [c for c in cols if c in ANGLE_COLUMNS or c in GROUND_ANGLE_TARGETS]
    check_radians(path, cols, {c: declared_deg.get(c, declared_deg.get("trunk", True))
                               for c in angle_cols}, time, lines, labels, fix)
    if opensim:
        check_degrees(path, cols, {c: not declared_deg["trunk"] for c in angle_cols}, time,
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
        frame_problems(path, time, hip, cols, params, float(meta["body_height_m"]),
                       model_slope if fset.slope_deg is None else fset.slope_deg, fset.kind, labels)
    check_rom(path, cols, time, lines, params, labels)
    check_mesh(path, dt, mesh_step, lines)
    t_td, source, estimate = find_touchdown(path, time, hip, cols, meta, params, lines, dt,
                                            min_duration_before, required_after)
    meta.setdefault("sampling_rate_hz", 1.0 / dt)
    meta.update(notes)
    if opensim and (preset or columns):
        meta["column_map"] = {"preset": preset, "columns": dict(columns or {})}
    angles = pd.DataFrame({c: cols[c] for c in ANGLE_COLUMNS})
    return Recording(time=time, hip=hip, angles=angles, meta=meta, path=path,
                     touchdown_time=t_td, touchdown_source=source, touchdown_estimate=estimate)
