"""The loader's checks of a recording: time, metadata and units, radians/degrees, range of motion,
the collocation mesh and the frame. Every rejection is a :class:`RecordingError` naming the file,
the column and, for data, the row (rules and thresholds: docs/recording-format.md).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from skiacl.data.format import COLUMNS, FORMAT_NAME, FORMAT_VERSION, UNITS, RecordingError, fail
from skiacl.data.kinematics import ANGLE_COLUMNS, SkiGeometry, leg_points

UNIFORM_TIME_RTOL = 1e-3
SAMPLING_RATE_RTOL = 1e-3
SLOPE_TOLERANCE_DEG = 0.05
RADIANS_MAX_ABS = 2.0 * math.pi
RADIANS_MAX_RANGE = 3.0
ROM_MARGIN_DEG = 5.0
MESH_SAMPLING_RATIO = 2.0
BODY_HEIGHT_RANGE_M = (1.0, 2.5)
BODY_MASS_RANGE_KG = (20.0, 250.0)
#: A slope-frame hip path whose fitted dy/dx is within this of -tan(slope) descends with the
#: horizontal, as a ground-frame path does (slope frame: about 0 on the snow, -0.2 in flight).
GROUND_PATH_TOLERANCE = 0.12
#: Median ski angle (deg) within this of -+slope: the skis lie along a horizontal surface tilted
#: by the slope, i.e. the trunk angle is in another frame than the one declared.
SKI_FRAME_TOLERANCE_DEG = 8.0
HIP_HEIGHT_RANGE_M = (0.0, 2.5)


def check_increasing(path: Path, time: np.ndarray, lines: list[int]) -> None:
    """Time strictly increasing (RecordingError naming the row otherwise)."""
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        fail(path, f"time does not increase (previous row has {time[i - 1]:.6g} s)",
             column="time", row=i + 1, line=lines[i], time=time[i])


def nonuniform_row(time: np.ndarray) -> int | None:
    """Index of the first sample whose step from the previous one differs from the median step
    by more than :data:`UNIFORM_TIME_RTOL` of it; None for uniform time."""
    steps = np.diff(time)
    step = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - step) > UNIFORM_TIME_RTOL * step)
    return int(bad[0]) + 1 if bad.size else None


def check_time(path: Path, time: np.ndarray, lines: list[int]) -> float:
    """Strictly increasing and uniform; returns the nominal sampling interval."""
    check_increasing(path, time, lines)
    i = nonuniform_row(time)
    if i is not None:
        steps = np.diff(time)
        step = float(np.median(steps))
        fail(path, f"time is not uniformly sampled: step {steps[i - 1]:.6g} s from the "
             f"previous row, the median step is {step:.6g} s (tolerance "
             f"{UNIFORM_TIME_RTOL:g} of the step)",
             column="time", row=i + 1, line=lines[i], time=time[i])
    return float((time[-1] - time[0]) / (time.size - 1))


def _number(meta, key, path, side) -> float:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RecordingError(f"{side}: metadata '{key}' must be a finite number, got {value!r} "
                             f"(recording {path})")
    return float(value)


def validate_meta(meta: dict, path: Path, side: Path | str, required: tuple[str, ...],
                  params: Mapping) -> None:
    """Required keys present; format and version (when required), ``synthetic`` a bool; slope,
    body height and mass (and the optional rate and touchdown time) finite numbers in range."""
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


def check_units(meta: dict, path: Path, side: Path) -> dict[str, str]:
    """The unit of every column from the side-car's ``units`` (angles "deg" or "rad")."""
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


def check_rate(meta: dict, path: Path, side, dt: float) -> None:
    """``sampling_rate_hz`` of the metadata (when given) matches the time step ``dt``."""
    rate = meta.get("sampling_rate_hz")
    if rate is None:
        return
    if abs(float(rate) * dt - 1.0) > SAMPLING_RATE_RTOL:
        fail(path, f"the time step {dt:.6g} s ({1.0 / dt:.6g} Hz) does not match "
             f"sampling_rate_hz {float(rate):g} in {side}", column="time")



def _rom_limits(params: Mapping) -> dict[str, tuple[float, float]]:
    j = params["joints"]
    return {"trunk": (-90.0, 90.0),
            "hip": (float(j["hip_min"]), float(j["hip_max"])),
            # gait2d knee angle is flexion negative; reporting knee flexion = -q_k
            "knee": (-float(j["knee_max"]), -float(j["knee_min"])),
            "ankle": (float(j["ankle_min"]), float(j["ankle_max"]))}


def check_radians(path: Path, cols: dict[str, np.ndarray], declared_deg: dict[str, bool],
                  time: np.ndarray, lines: list[int], labels: Mapping[str, str] | None = None,
                  how_to_fix: str = "units 'rad' in the side-car") -> None:
    """Angles that look like radians where degrees are declared (the rule in
    docs/recording-format.md)."""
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
            fail(path, f"values look like radians although degrees are declared: all "
                 f"|x| <= {peak:.3g} (largest at this row) and the range over the record is "
                 f"{span:.3g}, while a landing moves each joint by tens of degrees (rule: "
                 f"max|x| < 2 pi and range < 3). Convert to degrees, or declare radians "
                 f"({how_to_fix})", column=col, row=i + 1, line=lines[i], time=time[i],
                 labels=labels)


def check_degrees(path: Path, cols: dict[str, np.ndarray], declared_rad: dict[str, bool],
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
            fail(path, f"value {x[i]:.6g} looks like degrees although radians are declared: "
                 f"|x| > 2 pi rad (a full turn) is no joint angle in radians. Declare degrees "
                 f"({how_to_fix}) or convert the column to radians", column=col, row=i + 1,
                 line=lines[i], time=time[i], labels=labels)


def check_rom(path: Path, cols: dict[str, np.ndarray], time: np.ndarray, lines: list[int],
              params: Mapping, labels: Mapping[str, str] | None = None) -> None:
    """Every angle within its range of motion (:func:`_rom_limits`) +- :data:`ROM_MARGIN_DEG`."""
    limits = _rom_limits(params)
    for col in ANGLE_COLUMNS:
        lo, hi = limits[col.split("_")[0]]
        x = cols[col]
        bad = np.flatnonzero((x < lo - ROM_MARGIN_DEG) | (x > hi + ROM_MARGIN_DEG))
        if bad.size:
            i = int(bad[0])
            fail(path, f"{x[i]:.6g} deg is outside the range of motion {lo:g}..{hi:g} deg "
                 f"(+-{ROM_MARGIN_DEG:g} allowed); check the sign convention: trunk forward "
                 "lean +, hip flexion +, knee flexion +, ankle dorsiflexion + (a column preset "
                 "or a '-name' entry of the columns mapping negates a column)",
                 column=col, row=i + 1, line=lines[i], time=time[i], labels=labels)


def check_mesh(path: Path, dt: float, mesh_step: float | None, lines) -> None:
    """The sampling interval is at most :data:`MESH_SAMPLING_RATIO` mesh steps (no check without
    ``mesh_step``)."""
    if mesh_step is None:
        return
    if not mesh_step > 0:
        raise ValueError(f"mesh_step must be positive, got {mesh_step!r}")
    if dt > MESH_SAMPLING_RATIO * mesh_step * (1.0 + 1e-9):
        fail(path, f"sampling interval {dt:.6g} s ({1.0 / dt:.4g} Hz) is too coarse for the "
             f"mesh step {mesh_step:.6g} s: it may be at most {MESH_SAMPLING_RATIO:g} mesh "
             f"steps ({MESH_SAMPLING_RATIO * mesh_step:.6g} s); use a coarser mesh or a finer "
             "recording", column="time", row=2, line=lines[1])


def frame_problems(path: Path, time, hip, cols, params, body_height: float, slope: float,
                   kind: str, labels) -> None:
    """Positions or trunk angles that only make sense in another frame (RecordingError naming
    the setting recording.frame)."""
    other = "ground" if kind == "slope" else "slope"
    setting = (f"recording.frame.kind: {other} (in a side-car: \"frame\": {{\"kind\": "
               f"\"{other}\"}}); now {kind}")
    tan_a = math.tan(math.radians(slope))
    if np.ptp(hip[:, 0]) > 0.5:
        dydx = float(np.polyfit(hip[:, 0], hip[:, 1], 1)[0])
        if abs(dydx + tan_a) < GROUND_PATH_TOLERANCE and abs(dydx) > 0.3:
            fail(path, f"the hip falls {-dydx:.3g} m per m along x, as a path in a horizontal "
                 f"frame does on a {slope:g} deg slope (tan = {tan_a:.3g}); in the slope frame "
                 f"it stays near the snow's height. The positions look like OpenSim's ground "
                 f"frame: set {setting}", column="hip_y", labels=labels)
    y = float(np.median(hip[:, 1]))
    if not HIP_HEIGHT_RANGE_M[0] < y < HIP_HEIGHT_RANGE_M[1]:
        fail(path, f"median hip height {y:.3g} m above the snow is outside "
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
            fail(path, f"with this trunk angle the right ski points {med:+.3g} deg from the snow "
                 f"surface (median over the record), about the slope angle {slope:g} deg: "
                 f"the trunk angle looks like it is given in the {frame} frame; set {setting}",
                 column="trunk", labels=labels)

