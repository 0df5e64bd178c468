"""Optimal control of the landing: direct collocation (implicit midpoint) with IPOPT.

* :mod:`.collocation` - mesh, transcription, scaling, bounds, independent residual check.
* :mod:`.objectives` - J2 (both problems) and OP_ref's tracking term J1.
* :mod:`.tracking` - OP_ref (tracking of the recording); :mod:`.study_reference` - the study's
  reference (refined, t1 aligned, OP_per(0) beside it).
* :mod:`.perturbed` - OP_per (perturbed, predictive); :mod:`.continuation`, :mod:`.refine`,
  :mod:`.multistart`, :mod:`.certify` - how its landings are solved, refined and checked.
* :mod:`.records`, :mod:`.analysis`, :mod:`.guesses` - solve records, derived quantities, guesses.
* :mod:`.settings` - the ``ocp`` section of the study config.
* :mod:`.io` - the reference solution on disk (HDF5).
"""
from .perturbed import PerturbedProblem, solve_base
from .records import BaseSolution, LandingResult, SolveRecord
from .settings import POSTURE, TRACKED, OcpSettings
from .study_reference import solve_study_reference
from .tracking import ReferenceSolution, TrackingData, solve_reference

__all__ = ["BaseSolution", "solve_base", "LandingResult", "PerturbedProblem", "ReferenceSolution", "SolveRecord", "TrackingData",
           "solve_reference", "solve_study_reference", "OcpSettings", "POSTURE", "TRACKED"]
