"""The recorded landing as OP_ref tracks it: coordinates in the model's internal units against time."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["TrackingData"]


@dataclass
class TrackingData:
    """Recorded coordinates in the model's internal units (m, rad, gait2d signs) against time."""

    time: np.ndarray
    values: dict
    touchdown_estimate: float
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_recording(cls, rec) -> "TrackingData":
        """Tracking data from a :class:`skiacl.data.Recording` (converted to internal units)."""
        mc = rec.model_coordinates()
        values = {"hip_x": mc["hip_x"], "hip_y": mc["hip_y"], "trunk": mc["th_T"]}
        for side in ("r", "l"):
            for joint in ("hip", "knee", "ankle"):
                values[f"{joint}_{side}"] = mc[f"q_{joint}_{side}"]
        return cls(np.asarray(rec.time, float), values, float(rec.touchdown_time), dict(rec.meta))

    def at(self, name: str, t: np.ndarray) -> np.ndarray:
        """Linear interpolation of one coordinate at times ``t``."""
        return np.interp(t, self.time, self.values[name])
