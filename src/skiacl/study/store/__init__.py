"""HDF5 storage of perturbed landings: one file per shard, one merged file per study.

Format ``skiacl-landings`` (the layout, attributes and guarantees: ``docs/hdf5-layout.md``):
``/landings`` (one row per landing), ``/trajectories`` (study mesh), ``/refined`` (each landing's
last refinement level) and ``/timing`` (wall clock, outside :func:`content_hash`). Submodules:
:mod:`.layout` (constants, datasets, attributes), :mod:`.read`, :mod:`.write` (shards, rewritten
shards, atomic content-stamped files) and :mod:`.merge`.
"""
from __future__ import annotations

from .layout import FORMAT, FORMAT_VERSION, StoreError
from .merge import merge_shards
from .read import content_hash, read_landings, read_provenance, read_trajectory, verify_content
from .write import rewrite_shard, write_shard

__all__ = ["FORMAT", "FORMAT_VERSION", "StoreError", "write_shard", "read_landings", "read_trajectory",
           "read_provenance", "merge_shards", "rewrite_shard", "content_hash", "verify_content"]
