"""Touchdown in a recording: from the metadata or estimated by the forward kinematics of the skis,
and the record length the problems need around it (docs/recording-format.md, "Touchdown").
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from skiacl.data.format import RecordingWarning, fail
from skiacl.data.kinematics import ANGLE_COLUMNS, SkiGeometry, lowest_ski_point, touchdown_index

TOUCHDOWN_AGREEMENT_S = 0.02
#: Record length before/after touchdown is checked to within this fraction of the median sample
#: interval: an end within half a sample of the required one is the sample nearest to it.
WINDOW_TOLERANCE_SAMPLES = 0.5


def window_tolerance(time: np.ndarray) -> float:
    """How far (s) a record may fall short of a required window before or after touchdown:
    :data:`WINDOW_TOLERANCE_SAMPLES` of its median sample interval."""
    time = np.asarray(time, float)
    return WINDOW_TOLERANCE_SAMPLES * float(np.median(np.diff(time))) if time.size > 1 else 0.0


def find_touchdown(path: Path, time, hip, cols, meta, params, lines, dt,
                   min_before: float, after: float) -> tuple[float, str, float | None]:
    """``(touchdown time, source, kinematic estimate)``: ``touchdown_time_s`` of the metadata
    ("metadata") or the first sample with a ski on the snow ("kinematics"); checks the record
    holds ``min_before`` s before and ``after`` s after it (within :func:`window_tolerance`)."""
    geom = SkiGeometry.from_params(params, float(meta["body_height_m"]))
    low = lowest_ski_point(hip, {c: cols[c] for c in ANGLE_COLUMNS}, geom)
    idx = touchdown_index(low)
    estimate = float(time[idx]) if idx is not None else None
    t_meta = meta.get("touchdown_time_s")
    if t_meta is not None:
        t_td, source = float(t_meta), "metadata"
        if not time[0] <= t_td <= time[-1]:
            fail(path, f"touchdown_time_s {t_td:g} s of the metadata lies outside the record "
                 f"({time[0]:g}..{time[-1]:g} s)", column="time")
        if estimate is not None and abs(estimate - t_td) > max(TOUCHDOWN_AGREEMENT_S, 2 * dt):
            warnings.warn(f"{path}: touchdown_time_s {t_td:g} s of the metadata and the "
                          f"kinematic estimate {estimate:g} s (first sample with a ski on the "
                          "snow) differ; the metadata value is used", RecordingWarning,
                          stacklevel=3)
    else:
        if idx is None:
            i = int(np.argmin(low))
            fail(path, f"the skis never reach the snow: the lowest ski point from the "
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
        fail(path, f"record too short before touchdown: it starts at {time[0]:.6g} s and "
             f"touchdown ({how}) is at {t_td:.6g} s (data row {i_td + 1}), only "
             f"{t_td - time[0]:.6g} s; min_duration_before = {min_before:g} s is needed",
             column="time", row=1, line=lines[0], time=time[0])
    if time[-1] - t_td < after - eps:
        n = time.size
        fail(path, f"record too short after touchdown: it ends at {time[-1]:.6g} s and "
             f"touchdown ({how}) is at {t_td:.6g} s (data row {i_td + 1}), only "
             f"{time[-1] - t_td:.6g} s; required_after = {after:g} s is needed",
             column="time", row=n, line=lines[-1], time=time[-1])
    return t_td, source, estimate

