"""Optimal control of the landing: direct collocation (implicit midpoint) with IPOPT.

* :mod:`.collocation` - mesh, transcription, scaling, bounds, independent residual check.
* :mod:`.problems` - OP_ref (tracking) and OP_per (perturbed, predictive), solve records.
* :mod:`.settings` - the ``ocp`` section of the study config.
* :mod:`.io` - the reference solution on disk (HDF5).
"""
from .problems import (BaseSolution, LandingResult, PerturbedProblem, ReferenceSolution, SolveRecord, TrackingData,
                       solve_base, solve_reference, solve_study_reference)
from .settings import POSTURE, TRACKED, OcpSettings

__all__ = ["BaseSolution", "solve_base", "LandingResult", "PerturbedProblem", "ReferenceSolution", "SolveRecord", "TrackingData",
           "solve_reference", "solve_study_reference", "OcpSettings", "POSTURE", "TRACKED"]
