"""What a solve returns: the SolveRecord of one IPOPT solve (:func:`make_record`), OP_per(0)'s
BaseSolution, one perturbed landing's LandingResult, and a copy of settings with fields changed."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from .analysis import Analysis, analyse
from .collocation import Transcription, max_dynamics_violation
from .settings import OcpSettings

__all__ = ["OK_STATUS", "SolveRecord", "BaseSolution", "LandingResult", "make_record", "solve_status", "timing_split",
           "replace_settings"]


OK_STATUS = ("converged", "acceptable")  # the statuses of a solve whose solution counts


def solve_status(stats: dict) -> str:
    """converged / acceptable / failed from IPOPT's return status in CasADi's ``stats``."""
    rs = stats.get("return_status", "")
    if rs == "Solve_Succeeded":
        return "converged"
    if rs == "Solved_To_Acceptable_Level":
        return "acceptable"
    return "failed"


def timing_split(stats: dict, wall: float) -> dict:
    """Seconds of one solve in NLP function evaluations (objective, constraints and their
    derivatives, from CasADi's statistics) and in the rest of IPOPT (mostly the linear solver)."""
    fn = sum(float(v) for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    return {"function_seconds": fn, "total_seconds": float(wall), "other_seconds": float(wall - fn)}


@dataclass
class SolveRecord:
    """What every solve returns: status, solver figures, trajectories and derived quantities."""

    status: str  # converged / acceptable / failed
    return_status: str  # IPOPT's return status
    iterations: int
    objective: float
    max_violation: float  # re-evaluated on the solution, scaled residual units
    bound_violation: float  # largest violation of the variable bounds
    wall_seconds: float
    timing: dict
    t: np.ndarray  # node times (s)
    X: np.ndarray
    U: np.ndarray
    analysis: Analysis
    attempts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Converged or acceptable, with the dynamics holding on re-check."""
        return self.status in OK_STATUS


def make_record(tr: Transcription, sol: dict, lbx, ubx, touchdown_force_n: float, attempts: list) -> SolveRecord:
    """The SolveRecord of one IPOPT solve ``sol`` (:meth:`Transcription.solve`) with bounds ``lbx``,
    ``ubx``: status (failed when the re-evaluated dynamics residual exceeds 1e-4), solver figures,
    trajectories and :func:`~skiacl.ocp.analysis.analyse` with ``touchdown_force_n`` (N)."""
    X, U = tr.unpack(sol["z"])
    viol = max_dynamics_violation(tr.model, tr.mesh, X, U)
    bviol = float(max(np.max(lbx - sol["z"]), np.max(sol["z"] - ubx), 0.0))
    stats = sol["stats"]
    status = solve_status(stats)
    if status != "failed" and viol > 1e-4:
        status = "failed"
    return SolveRecord(status, str(stats.get("return_status", "")), int(stats.get("iter_count", -1)), sol["f"],
                       viol, bviol, sol["wall"], timing_split(stats, sol["wall"]), tr.mesh.nodes, X, U,
                       analyse(tr.model, tr.mesh, X, touchdown_force_n), attempts)


@dataclass
class BaseSolution:
    """OP_per(0): the unperturbed landing solved with OP_per's objective and boundary conditions.
    Every OP_per(eps) starts from its states X, excitations U and IPOPT multipliers (scaled
    decision variables of the OP_per transcription, so they fit only the same mesh)."""

    X: np.ndarray
    U: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    status: str
    return_status: str
    iterations: int
    objective: float
    wall_seconds: float
    sensitivity: object = None  # skiacl.ocp.continuation.Sensitivity: dz*/deps at this solution (or None)
    starts: list = field(default_factory=list)  # every start solved (solve_base): options, status, J2, iterations


@dataclass
class LandingResult:
    """One perturbed landing: its perturbation (deg, POSTURE order) and its solve record."""

    index: int
    eps_deg: np.ndarray
    record: SolveRecord
    refinement: object = None  # skiacl.ocp.refine.Refinement (ocp.refinement enabled), else None
    certification: object = None  # skiacl.ocp.certify.Choice (the landing was certified), else None

    @property
    def final(self) -> SolveRecord:
        """The solve the landing reports: the last successful refinement level's, else ``record``."""
        rf = self.refinement
        return rf.record if (rf is not None and rf.final_level > 0 and rf.record is not None) else self.record

    @property
    def iterations(self) -> int:
        """Every IPOPT iteration of the landing: the study mesh's attempts and each refinement level."""
        rf = self.refinement
        extra = sum(max(0, int(lv.iterations)) for lv in rf.levels[1:]) if rf is not None else 0
        return int(self.record.iterations) + int(extra)


def replace_settings(s: OcpSettings, **changes) -> OcpSettings:
    """A deep copy of settings ``s`` with the fields ``changes`` set."""
    out = copy.deepcopy(s)
    for k, v in changes.items():
        setattr(out, k, v)
    return out
