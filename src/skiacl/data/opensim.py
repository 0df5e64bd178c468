"""OpenSim in and out: column presets, the ground -> slope frame transform, .sto/.mot tables.

The presets' names, signs and sources and the transform's equations: docs/opensim-presets.md.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..fileio import write_text_atomic

__all__ = ["GROUND_TARGETS", "Preset", "PRESETS", "preset_columns", "hip_offset_for", "FrameSettings",
           "ground_to_slope", "slope_to_ground", "resample_uniform", "preset_table", "write_table",
           "read_table", "format_number"]

#: Targets that only exist in OpenSim's ground frame (turned into hip_x, hip_y, trunk).
GROUND_TARGETS = ("pelvis_tx", "pelvis_ty", "pelvis_tilt", "lumbar_extension")
#: Targets in degrees or radians as the file declares (converted with inDegrees).
GROUND_ANGLE_TARGETS = ("pelvis_tilt", "lumbar_extension")


@dataclass(frozen=True)
class Preset:
    """A named column map (file column -> target, ``-`` negates) with its sources."""

    name: str
    columns: Mapping[str, str]
    hip_offset_m: tuple[float, float]
    source: str
    signs: str


def _leg_columns(knee: str) -> dict[str, str]:
    out = {}
    for s in ("r", "l"):
        out[f"hip_flexion_{s}"] = f"hip_{s}"
        out[f"knee_angle_{s}"] = f"{knee}knee_{s}"
        out[f"ankle_angle_{s}"] = f"ankle_{s}"
    return out


_PELVIS = {"time": "time", "pelvis_tx": "pelvis_tx", "pelvis_ty": "pelvis_ty",
           "pelvis_tilt": "pelvis_tilt", "lumbar_extension": "lumbar_extension"}


def _moco_columns() -> dict[str, str]:
    out = {"time": "time"}
    for joint in ("ground_pelvis", "groundPelvis"):
        for c in ("pelvis_tx", "pelvis_ty", "pelvis_tilt"):
            out[f"/jointset/{joint}/{c}/value"] = c
    out["/jointset/back/lumbar_extension/value"] = "lumbar_extension"
    out["/jointset/lumbar/lumbar/value"] = "lumbar_extension"
    for s in ("r", "l"):
        out[f"/jointset/hip_{s}/hip_flexion_{s}/value"] = f"hip_{s}"
        out[f"/jointset/knee_{s}/knee_angle_{s}/value"] = f"-knee_{s}"
        out[f"/jointset/walker_knee_{s}/knee_angle_{s}/value"] = f"knee_{s}"
        out[f"/jointset/ankle_{s}/ankle_angle_{s}/value"] = f"ankle_{s}"
    out["/jointset/skiacl_slope/hip_x/value"] = "hip_x"
    out["/jointset/skiacl_slope/hip_y/value"] = "hip_y"
    out["/jointset/skiacl_slope/trunk/value"] = "-trunk"
    return out


_GAIT2392_HIP = (-0.0707, -0.0661)
PRESETS: dict[str, Preset] = {
    "gait2392": Preset(
        "gait2392", {**_PELVIS, **_leg_columns("-")}, _GAIT2392_HIP,
        "opensim-org/opensim-models Models/Gait2392_Simbody/gait2392_millard2012muscle.osim "
        "(coordinate ranges, hip_r location in pelvis_offset); IK output example "
        "Gait2392_Simbody/OutputReference/subject01_walk1_ik.mot",
        "knee_angle flexion negative (range -120..10 deg); hip flexion +, ankle dorsiflexion +, "
        "pelvis_tilt and lumbar_extension + = back"),
    "rajagopal2015": Preset(
        "rajagopal2015", {**_PELVIS, **_leg_columns("")}, (-0.056276, -0.07849),
        "opensim-org/opensim-models Models/RajagopalModel/Rajagopal2015.osim (now "
        "Models/Rajagopal/Rajagopal2016.osim): walker_knee_r range 0..120 deg, hip_r location "
        "in pelvis; IK output example Pipelines/Rajagopal/outputReference/ResultsIK/"
        "subject01_run_IK.mot",
        "knee_angle flexion positive (range 0..120 deg); hip flexion +, ankle dorsiflexion +, "
        "pelvis_tilt and lumbar_extension + = back"),
    "moco": Preset(
        "moco", _moco_columns(), _GAIT2392_HIP,
        "opensim-org/opensim-core OpenSim/Examples/Moco: example2DWalking/referenceCoordinates.sto "
        "(gait10dof18musc, joints groundPelvis, knee_r, lumbar) and example3DWalking/"
        "*_solution.sto (Rajagopal: ground_pelvis, walker_knee_r, back)",
        "path-style /jointset/<joint>/<coordinate>/value; knee under knee_* flexion negative, "
        "under walker_knee_* flexion positive"),
}


def hip_offset_for(name: str, header: Sequence[str]) -> tuple[float, float]:
    """The preset's hip joint centre in the pelvis frame (m); for ``moco`` Rajagopal's when the
    file's knee joint is Rajagopal's ``walker_knee_*``, gait2392's otherwise."""
    if name == "moco" and any(h.startswith("/jointset/walker_knee_") for h in header):
        return PRESETS["rajagopal2015"].hip_offset_m
    return PRESETS[name].hip_offset_m


def preset_columns(name: str | None) -> dict[str, str]:
    """The column map of preset ``name`` (``{}`` for None); ValueError naming the choices."""
    if name is None:
        return {}
    if name not in PRESETS:
        raise ValueError(f"unknown column preset {name!r}; expected one of {', '.join(PRESETS)}")
    return dict(PRESETS[name].columns)


@dataclass(frozen=True)
class FrameSettings:
    """Where the file's positions and trunk angle live (see docs/opensim-presets.md).

    ``kind`` "slope" (the recording's own frame, no transform) or "ground" (OpenSim's horizontal
    ground frame); ``slope_deg`` the slope angle (deg, None: the model's); ``origin_m`` a snow
    surface point in ground coordinates (m); ``hip_offset_m`` the hip joint centre in the pelvis
    frame (m, None: the preset's).
    """

    kind: str = "slope"
    slope_deg: float | None = None
    origin_m: tuple[float, float] = (0.0, 0.0)
    hip_offset_m: tuple[float, float] | None = None

    @classmethod
    def from_mapping(cls, d: Mapping | "FrameSettings" | None) -> "FrameSettings":
        """From a config mapping (keys as the fields); unknown keys are a ValueError."""
        if isinstance(d, FrameSettings):
            return d
        d = dict(d or {})
        known = {"kind", "slope_deg", "origin_m", "hip_offset_m"}
        extra = sorted(set(d) - known)
        if extra:
            raise ValueError(f"frame: unknown key(s) {extra}; expected some of {sorted(known)}")
        kind = d.get("kind", "slope")
        if kind not in ("slope", "ground"):
            raise ValueError(f"frame.kind = {kind!r}: expected 'slope' or 'ground'")
        off = d.get("hip_offset_m")
        return cls(kind=kind, slope_deg=None if d.get("slope_deg") is None else float(d["slope_deg"]),
                   origin_m=tuple(float(v) for v in d.get("origin_m", (0.0, 0.0))),
                   hip_offset_m=None if off is None else tuple(float(v) for v in off))

    def as_dict(self) -> dict:
        """Plain JSON-able mapping (for metadata and provenance)."""
        return {"kind": self.kind, "slope_deg": self.slope_deg, "origin_m": list(self.origin_m),
                "hip_offset_m": None if self.hip_offset_m is None else list(self.hip_offset_m)}


def _rot(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(theta) @ v row by row; theta (n,) rad, v (n, 2) or (2,)."""
    c, s = np.cos(theta), np.sin(theta)
    v = np.broadcast_to(v, (np.size(theta), 2))
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]])


def ground_to_slope(cols: Mapping[str, np.ndarray], slope_deg: float, origin_m: Sequence[float],
                    hip_offset_m: Sequence[float] | None) -> dict[str, np.ndarray]:
    """Ground-frame columns -> slope-frame recording columns (angles in degrees).

    ``cols`` holds either ``pelvis_tx``, ``pelvis_ty`` (m), ``pelvis_tilt`` (deg) and optionally
    ``lumbar_extension`` (deg), or ``hip_x``, ``hip_y`` (m, hip centre in the horizontal frame) and
    ``trunk`` (deg, forward lean from the vertical); plus ``hip_r``, ``hip_l`` (deg). Returns
    ``hip_x``, ``hip_y`` (m, slope frame), ``trunk`` (deg, forward lean from the slope normal),
    ``hip_r``, ``hip_l`` (deg, re-referenced to the trunk when lumbar extension is given).
    """
    a = math.radians(float(slope_deg))
    origin = np.asarray(origin_m, dtype=float)
    out: dict[str, np.ndarray] = {}
    if "pelvis_tx" in cols:
        if hip_offset_m is None:
            raise ValueError("hip_offset_m is needed to move the pelvis origin to the hip joint centre")
        tilt = np.radians(np.asarray(cols["pelvis_tilt"], float))
        lumbar = np.radians(np.asarray(cols.get("lumbar_extension", np.zeros_like(tilt)), float))
        hip_g = np.column_stack([cols["pelvis_tx"], cols["pelvis_ty"]]) + _rot(tilt, np.asarray(hip_offset_m, float))
        th_ground = tilt + lumbar
    else:
        lumbar = np.zeros(np.size(cols["hip_x"]))
        hip_g = np.column_stack([cols["hip_x"], cols["hip_y"]])
        th_ground = -np.radians(np.asarray(cols["trunk"], float))
    p = _rot(np.full(hip_g.shape[0], a), hip_g - origin)
    out["hip_x"], out["hip_y"] = p[:, 0], p[:, 1]
    out["trunk"] = -np.degrees(th_ground + a)
    for s in ("r", "l"):
        out[f"hip_{s}"] = np.asarray(cols[f"hip_{s}"], float) - np.degrees(lumbar)
    return out


def slope_to_ground(hip_xy: np.ndarray, trunk_deg: np.ndarray, slope_deg: float,
                    origin_m: Sequence[float], hip_offset_m: Sequence[float]) -> dict[str, np.ndarray]:
    """Inverse of :func:`ground_to_slope` with lumbar extension 0: ``pelvis_tx``, ``pelvis_ty``
    (m), ``pelvis_tilt`` (deg, + back) from the hip centre in the slope frame (m) and the trunk's
    forward lean from the slope normal (deg)."""
    a = math.radians(float(slope_deg))
    hip_xy = np.atleast_2d(np.asarray(hip_xy, float))
    tilt = -np.radians(np.asarray(trunk_deg, float)) - a
    hip_g = _rot(np.full(hip_xy.shape[0], -a), hip_xy) + np.asarray(origin_m, float)
    pelvis = hip_g - _rot(tilt, np.asarray(hip_offset_m, float))
    return {"pelvis_tx": pelvis[:, 0], "pelvis_ty": pelvis[:, 1], "pelvis_tilt": np.degrees(tilt)}


def resample_uniform(time: np.ndarray, cols: Mapping[str, np.ndarray],
                     rate_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Linear interpolation of ``cols`` onto a uniform grid from ``time[0]`` at ``rate_hz`` (Hz),
    ending at the last grid point not after ``time[-1]`` (within 1e-9 of a step)."""
    time = np.asarray(time, float)
    if not rate_hz > 0:
        raise ValueError(f"resample rate must be positive, got {rate_hz!r}")
    dt = 1.0 / float(rate_hz)
    n = int(math.floor((time[-1] - time[0]) / dt + 1e-9)) + 1
    grid = time[0] + dt * np.arange(n)
    return grid, {k: np.interp(grid, time, np.asarray(v, float)) for k, v in cols.items() if k != "time"}


def preset_table(rep: Mapping[str, np.ndarray], t: np.ndarray, preset: str, slope_deg: float,
                 origin_m: Sequence[float] = (0.0, 0.0)) -> dict[str, np.ndarray]:
    """Columns of an OpenSim coordinates table under ``preset``'s names, in OpenSim's ground frame
    and in degrees, from reporting coordinates ``rep`` (``hip_x``, ``hip_y`` in m, slope frame; the
    seven angles in deg): ``time``, pelvis tilt / tx / ty (:func:`slope_to_ground` with the
    preset's hip joint centre), lumbar extension 0, hip flexion, knee angle with the preset's sign,
    ankle angle. The inverse of loading with the preset and ``frame={"kind": "ground"}``."""
    pre = PRESETS[preset]
    first: dict[str, str] = {}          # target (with its sign) -> the preset's first column for it
    for col, target in pre.columns.items():
        first.setdefault(target, col)
    joints = {}
    for side in ("r", "l"):
        for joint in ("hip", "knee", "ankle"):
            target = f"{joint}_{side}"
            if target in first:
                joints[first[target]] = np.asarray(rep[target], float)
            else:
                joints[first["-" + target]] = -np.asarray(rep[target], float)
    offset = hip_offset_for(preset, list(joints))       # moco: the knee joint's model decides
    ground = slope_to_ground(np.column_stack([rep["hip_x"], rep["hip_y"]]), rep["trunk"], slope_deg,
                             origin_m, offset)
    cols = {"time": np.asarray(t, float)}
    for name in ("pelvis_tilt", "pelvis_tx", "pelvis_ty"):
        cols[first[name]] = ground[name]
    cols[first["lumbar_extension"]] = np.zeros_like(ground["pelvis_tilt"])
    cols.update(joints)
    return cols


# --------------------------------------------------------------------------- .sto/.mot tables

def format_number(v: float) -> str:
    """Shortest text that reads back as the same float64 (``repr``); NaN as ``nan``."""
    v = float(v)
    return "nan" if v != v else repr(v)


def write_table(path: str | os.PathLike, columns: Mapping[str, np.ndarray], header: Mapping[str, object],
                *, title: str | None = None, comments: Sequence[str] = ()) -> Path:
    """Write an OpenSim storage table (``.sto``/``.mot``): optional title line, ``key=value``
    header lines (``nRows``/``nColumns`` added), comment lines, ``endheader``, a tab-separated
    column row (``time`` first) and the data at full precision. Atomic: temporary file in the same
    directory, fsync, ``os.replace``."""
    path = Path(path)
    names = list(columns)
    if not names or names[0] != "time":
        raise ValueError("write_table: the first column must be 'time'")
    data = np.column_stack([np.asarray(columns[c], float) for c in names])
    lines = [title] if title else []
    head = dict(header)
    head.setdefault("version", 1)
    head["nRows"] = data.shape[0]
    head["nColumns"] = data.shape[1]
    for k, v in head.items():
        text = str(v)
        if "\n" in text:
            raise ValueError(f"write_table: header value of {k!r} has a line break")
        lines.append(f"{k}={text}")
    lines += [c for c in comments]
    lines.append("endheader")
    lines.append("\t".join(names))
    lines += ["\t".join(format_number(v) for v in row) for row in data]
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


@dataclass
class Table:
    """An OpenSim table as read by :func:`read_table`: ``header`` (key=value lines), ``names``
    (column row), ``data`` (rows x columns, float64)."""

    header: dict[str, str]
    names: list[str]
    data: np.ndarray = field(repr=False)

    def column(self, name: str) -> np.ndarray:
        """One column by its name (KeyError naming the table's columns otherwise)."""
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no column {name!r}") from None


def read_table(path: str | os.PathLike) -> Table:
    """Read a ``.sto``/``.mot`` table written by :func:`write_table` or OpenSim (no checks beyond
    the shape; recordings go through :func:`skiacl.data.load_recording`)."""
    path = Path(path)
    lines = path.read_text(encoding="utf-8-sig").splitlines()
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    header = {}
    for ln in lines[:end]:
        if "=" in ln:
            k, v = ln.split("=", 1)
            header[k.strip()] = v.strip()
    body = [ln for ln in lines[end + 1:] if ln.strip()]
    names = body[0].rstrip().split("\t")
    data = np.array([[float(x) for x in ln.rstrip().split("\t")] for ln in body[1:]], dtype=float)
    return Table(header, names, data.reshape(-1, len(names)))
