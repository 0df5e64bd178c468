"""The SYNTHETIC demonstration landing as an OpenSim coordinates file (``skiacl opensim-example``),
for trying the OpenSim path of the workflow: load the shipped recording, write it under a preset.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from skiacl.config import REPO_ROOT
from skiacl.data.load import load_recording
from skiacl.data.opensim import PRESETS, preset_table, write_table
from skiacl.fileio import write_text_atomic

__all__ = ["write_example"]


def write_example(path: str | os.PathLike, preset: str, recording: str | os.PathLike | None = None) -> Path:
    """Write the SYNTHETIC demonstration landing (``data/recordings/synthetic_landing.csv``, or
    ``recording``) as an OpenSim coordinates file (degrees, ground frame, ``preset``'s names, a
    header in the style of OpenSim's IK output) with a JSON side-car holding the metadata the
    loader needs; the preset and the frame are *not* in the side-car (give them in the config or
    on the command line). For trying the OpenSim path of the workflow; not a measurement."""
    src = Path(recording) if recording else REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv"
    rec = load_recording(src)
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; expected one of {', '.join(PRESETS)}")
    rep = {"hip_x": rec.hip[:, 0], "hip_y": rec.hip[:, 1], **{c: rec.angles[c].to_numpy() for c in rec.angles}}
    cols = preset_table(rep, rec.time, preset, float(rec.meta["slope_deg"]))
    path = Path(path)
    write_table(path, cols, {"inDegrees": "yes"}, title="Coordinates",
                comments=["", f"SYNTHETIC demonstration landing ({src.name}) in OpenSim's ground frame, "
                          f"column preset {preset}", ""])
    synthetic = bool(rec.meta.get("synthetic"))
    side = {"synthetic": synthetic, "slope_deg": rec.meta["slope_deg"], "body_mass_kg": rec.meta["body_mass_kg"],
            "body_height_m": rec.meta["body_height_m"],
            "source": (("SYNTHETIC demonstration landing: " if synthetic else "") + f"{src.name} written by "
                       f"skiacl.data.opensim.write_example as an OpenSim file (preset {preset}, ground frame); "
                       f"origin: {rec.meta.get('source')}")}
    if rec.meta.get("touchdown_time_s") is not None:
        side["touchdown_time_s"] = rec.meta["touchdown_time_s"]
    write_text_atomic(path.with_suffix(".json"), json.dumps(side, indent=2) + "\n")
    return path
