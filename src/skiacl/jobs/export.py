"""Rule of ``workflow/rules/export.smk``: each group's medoid landing as OpenSim files
(``export_medoids``)."""
from __future__ import annotations

import os

from ..study.export import export_medoids
from ..study.medoid import medoid_landings
from .analysis import read_classification
from .environment import Log, read_json, stamp

__all__ = ["run_export_medoids"]


def run_export_medoids(out_dir: str | os.PathLike, landings_h5: str | os.PathLike,
                       classification_csv: str | os.PathLike, *, recording_json: str | os.PathLike | None = None,
                       mot_preset: str | None = "gait2392", log: Log = stamp) -> dict:
    """Export each group's medoid landing (``skiacl.study.medoid.medoid_landings`` on the
    classification) as OpenSim ``.sto`` (Moco style) and ``.mot`` (``mot_preset``'s names) with
    side-cars into ``out_dir`` (``skiacl.study.export``), plus ``index.json``. The side-cars'
    ``synthetic`` flag comes from the recording summary ``recording_json`` (SYNTHETIC if absent)."""
    medoids = medoid_landings(read_classification(classification_csv))
    synthetic = bool(read_json(recording_json).get("synthetic", True)) if recording_json else None
    return export_medoids(out_dir, landings_h5, medoids, mot_preset=mot_preset, synthetic=synthetic, log=log)
