"""A validated recording stored once, so that later jobs read it instead of validating again.

:func:`save_validated` writes a :class:`Recording` as :func:`load_recording` returned it (SI units,
angles in degrees in the reporting convention, after unit conversion, resampling and the frame
transform) to an HDF5 file; :func:`load_validated` gives it back exactly, every array bit for bit
and every scalar, text and metadata value equal. Layout: datasets ``time`` (n,), ``hip`` (n, 2) and
``angles/<column>`` (n,) for the seven angle columns; attributes ``format``
(:data:`STORE_FORMAT_NAME`), ``format_version`` (:data:`STORE_FORMAT_VERSION`), ``angle_columns``,
``meta``, ``path``, ``touchdown_time``, ``touchdown_source``, ``touchdown_estimate`` (JSON text, so
that None and nested metadata survive; floats are written by ``repr``, which reads back exactly)
and ``source_sha256`` (SHA-256 of the recording file when it exists at saving time, else "").
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from skiacl.data.format import Recording, RecordingError
from skiacl.fileio import atomic_path, sha256_file

__all__ = ["STORE_FORMAT_NAME", "STORE_FORMAT_VERSION", "save_validated", "load_validated",
           "validated_source_sha256"]

STORE_FORMAT_NAME = "skiacl-validated-recording"
STORE_FORMAT_VERSION = 1
#: Attributes holding a JSON text, one per scalar, text or mapping field of :class:`Recording`.
_JSON_FIELDS = ("meta", "path", "touchdown_time", "touchdown_source", "touchdown_estimate")
_ARRAY_FIELDS = ("time", "hip")


def _json(path: Path, name: str, value: Any) -> str:
    try:
        return json.dumps(value, allow_nan=True, ensure_ascii=False)
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"{path}: cannot store field {name!r} of the recording ({exc})") from None


def save_validated(rec: Recording, path: str | os.PathLike) -> None:
    """Write ``rec`` to the HDF5 file ``path`` atomically (see the module docstring for the layout);
    :class:`RecordingError` naming the file and the field if a metadata value is not JSON data."""
    path = Path(path)
    columns = [str(c) for c in rec.angles.columns]
    attrs = {name: _json(path, name, value) for name, value in (
        ("meta", rec.meta), ("path", str(rec.path)), ("touchdown_time", rec.touchdown_time),
        ("touchdown_source", rec.touchdown_source), ("touchdown_estimate", rec.touchdown_estimate))}
    source = Path(rec.path)
    digest = sha256_file(source) if source.is_file() else ""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["format"] = STORE_FORMAT_NAME
            f.attrs["format_version"] = STORE_FORMAT_VERSION
            f.attrs["angle_columns"] = json.dumps(columns)
            for name, text in attrs.items():
                f.attrs[name] = text
            f.attrs["source_sha256"] = digest
            f.create_dataset("time", data=np.asarray(rec.time, dtype=np.float64))
            f.create_dataset("hip", data=np.asarray(rec.hip, dtype=np.float64))
            group = f.create_group("angles", track_order=True)
            for col in columns:
                group.create_dataset(col, data=rec.angles[col].to_numpy(dtype=np.float64))


def _attr(f: h5py.File, path: Path, name: str) -> Any:
    if name not in f.attrs:
        raise RecordingError(f"{path}: field {name!r} missing (attribute of a validated recording "
                             "written by skiacl.data.save_validated)")
    value = f.attrs[name]
    return value.decode("utf-8") if isinstance(value, bytes) else value


def _from_json(path: Path, name: str, text: Any) -> Any:
    try:
        return json.loads(str(text))
    except json.JSONDecodeError as exc:
        raise RecordingError(f"{path}: field {name!r} is not valid JSON ({exc.msg})") from None


def _dataset(f: h5py.File | h5py.Group, path: Path, name: str, where: str = "") -> np.ndarray:
    if name not in f or not isinstance(f[name], h5py.Dataset):
        raise RecordingError(f"{path}: field {where + name!r} missing (dataset of a validated "
                             "recording written by skiacl.data.save_validated)")
    return f[name][()]


def load_validated(path: str | os.PathLike) -> Recording:
    """The :class:`Recording` stored by :func:`save_validated`; :class:`RecordingError` naming the
    file and the field when the format attribute is not this store's or a field is missing."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: validated recording not found")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise RecordingError(f"{path}: not an HDF5 file ({exc})") from None
    with f:
        fmt = _attr(f, path, "format")
        if fmt != STORE_FORMAT_NAME:
            raise RecordingError(f"{path}: field 'format' is {fmt!r}, expected {STORE_FORMAT_NAME!r} "
                                 "(a validated recording written by skiacl.data.save_validated)")
        version = _attr(f, path, "format_version")
        if version != STORE_FORMAT_VERSION:
            raise RecordingError(f"{path}: field 'format_version' {version!r} is not supported "
                                 f"(this reader knows {STORE_FORMAT_VERSION})")
        columns = _from_json(path, "angle_columns", _attr(f, path, "angle_columns"))
        values = {name: _from_json(path, name, _attr(f, path, name)) for name in _JSON_FIELDS}
        arrays = {name: _dataset(f, path, name) for name in _ARRAY_FIELDS}
        if "angles" not in f or not isinstance(f["angles"], h5py.Group):
            raise RecordingError(f"{path}: field 'angles' missing (group of a validated recording "
                                 "written by skiacl.data.save_validated)")
        angles = pd.DataFrame({c: _dataset(f["angles"], path, c, "angles/") for c in columns})
    return Recording(time=arrays["time"], hip=arrays["hip"], angles=angles, meta=values["meta"],
                     path=Path(values["path"]), touchdown_time=values["touchdown_time"],
                     touchdown_source=values["touchdown_source"],
                     touchdown_estimate=values["touchdown_estimate"])


def validated_source_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of the recording file stored with the validated recording ("" if it was absent)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        return str(_attr(f, path, "source_sha256"))
