"""Recorded (and synthetic) landing kinematics: file formats, validation, generator.

* :mod:`skiacl.data.format` - the recording format: :class:`Recording`, :class:`RecordingError`,
  columns, units and metadata keys (the format and its checks: docs/recording-format.md).
* :mod:`skiacl.data.load` - :func:`load_recording` (``.csv`` + ``.json`` or OpenSim ``.mot``/``.sto``),
  built on :mod:`skiacl.data.readers`, :mod:`skiacl.data.checks` and :mod:`skiacl.data.touchdown`.
* :mod:`skiacl.data.writer` - :func:`write_recording`.
* :mod:`skiacl.data.validated` - :func:`save_validated` / :func:`load_validated`, a validated
  recording stored once (HDF5) for later jobs.
* :mod:`skiacl.data.opensim` - OpenSim column presets, the frame transform, ``.sto``/``.mot`` tables;
  :mod:`skiacl.data.opensim_example` writes the demonstration landing as an OpenSim file.
* :mod:`skiacl.data.synthetic` - the SYNTHETIC demonstration landing (not a measurement).
* :mod:`skiacl.data.kinematics` - leg and rigid-ski forward kinematics used for touchdown.
"""
from skiacl.data.format import Recording, RecordingError, RecordingWarning
from skiacl.data.load import load_recording
from skiacl.data.validated import load_validated, save_validated
from skiacl.data.writer import write_recording

__all__ = ["Recording", "RecordingError", "RecordingWarning", "load_recording",
           "write_recording", "save_validated", "load_validated"]
