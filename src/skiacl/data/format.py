"""The recording format: its columns, units and metadata keys, :class:`Recording` and its errors.

The format (``name.csv`` + ``name.json`` side-car, or OpenSim ``.mot``/``.sto``) and every check
the loader applies are described in docs/recording-format.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from skiacl.data.kinematics import ANGLE_COLUMNS, reporting_to_internal

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "COLUMNS", "UNITS", "FRAME_TEXT", "ANGLE_CONVENTION_TEXT",
           "CSV_REQUIRED_META", "ALWAYS_REQUIRED_META", "GROUND_TARGETS_ALL", "RecordingError",
           "RecordingWarning", "Recording", "fail"]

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


def fail(path, msg, **where) -> None:
    """Raise :class:`RecordingError` ``"<file>: column ..., data row ...: <msg>"`` (``where``: the
    keywords of the location: column, row, line, time, labels)."""
    raise RecordingError(f"{_where(path, **where)}: {msg}")
