"""Settings of the optimal-control problems OP_ref and OP_per (the study config's ``ocp`` section).

Defaults and their reasoning are documented in config/config.yaml and docs; this module only
holds them as typed values.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping

# settings that change how OP_per(eps) is solved but not the problem OP_per(0) (nor its solution)
SOLVE_PATH_ONLY = ("per_guess", "warm_start_from", "homotopy_steps", "ipopt_warm", "extra_starts", "continuation")

POSTURE = ("trunk", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
TRACKED = ("hip_x", "hip_y") + POSTURE


def _default_sigma() -> dict:
    return {"hip_x": 0.02, "hip_y": 0.02, "trunk": 2.0, "hip": 2.0, "knee": 2.0, "ankle": 2.0}


def _default_ipopt() -> dict:
    # mu_init 1e-3 instead of IPOPT's 0.1: measured on OP_ref over the impact window, 265 instead
    # of 760 iterations (the guess is close to feasible; a large initial barrier pushes it away).
    return {"tol": 1e-6, "constr_viol_tol": 1e-6, "acceptable_tol": 1e-4, "max_iter": 3000, "mu_init": 1e-3,
            "linear_solver": "mumps", "mumps_permuting_scaling": 0, "mumps_pivot_order": 2,
            "print_level": 0}


def _default_ipopt_warm() -> dict:
    # Used when OP_per(eps) starts from the solved OP_per(0) with its multipliers: start on a
    # small barrier and keep the warm start's primal and dual values where they are.
    return {"warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-6,
            "warm_start_bound_frac": 1e-6, "warm_start_slack_bound_push": 1e-6,
            "warm_start_slack_bound_frac": 1e-6, "warm_start_mult_bound_push": 1e-6}


def _default_continuation() -> dict:
    # OP_per(eps) followed from OP_per(0) along s*eps (skiacl.ocp.continuation): enabled, the first
    # step (1: one predicted step), halving on failure down to min_step, at most max_steps corrector
    # solves, the step doubled again after a success (grow), and the corrector's IPOPT options
    # merged over OP_per's warm-start options. Measured on the paper config (docs/performance.md,
    # landings 0-5): a small corrector barrier (mu_init 1e-6, at most 300 iterations, steps halved
    # down to 1/8) reached s = 1 on 1 of 6 at 3.2x today's CPU; the warm-start options with one
    # full step first on 6 of 6 at 2.1x; with two steps of 1/2 on 6 of 6 at 1.95x, with a lower J2
    # than today's path on 4 of the 6. Hence these defaults: two half steps, halved once at most.
    return {"enabled": False, "initial_step": 0.5, "min_step": 0.25, "max_steps": 4, "grow": False,
            "ipopt": {}}


def _default_codegen() -> dict:
    # -O1: gcc needs 31 s for the 4.8 MB of C of one interval's derivatives (measured); the
    # compiled Hessian evaluates 8.7x faster than CasADi's SX virtual machine at N = 48.
    return {"cache_dir": None, "compiler": "gcc", "flags": ["-O1"]}


@dataclass
class OcpSettings:
    """Mesh, objective weights, boundary-condition choices and solver options.

    Units: seconds, metres, degrees (sigma for angles), newtons.
    """

    mesh_step: float = 0.01
    mesh_fine_step: float | None = None
    mesh_fine_window: tuple = (0.03, 0.1)
    reference_after_touchdown: float = 0.4
    reference_before_touchdown: float | None = None
    sigma: dict = field(default_factory=_default_sigma)
    w_mus: float = 1.0
    touchdown_threshold: float = 10.0
    t1_before_touchdown: float = 0.1
    t1_alignment: str = "mesh"
    t1_alignment_tolerance: float = 0.001
    fix_velocities_at_t1: bool = True
    fix_ski_shape_at_t1: bool = True
    fix_muscle_states_at_t1: bool = False
    match_muscle_states_at_t1: bool = True
    homotopy_steps: int = 2
    per_guess: str = "kinematic"
    warm_start_from: str = "op_per_0"
    guess_cutoff_hz: float = 8.0
    straight_skis_at_start: bool = True
    reference_initial_velocity: str = "state"
    reference_muscle_steady_start: bool = True
    ipopt: dict = field(default_factory=_default_ipopt)
    ipopt_per: dict = field(default_factory=dict)
    ipopt_warm: dict = field(default_factory=_default_ipopt_warm)
    derivatives: str = "compiled"
    extra_starts: list = field(default_factory=list)
    continuation: dict = field(default_factory=_default_continuation)
    codegen: dict = field(default_factory=_default_codegen)
    refinement: dict = field(default_factory=dict)  # skiacl.ocp.refine.RefinementSettings

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> "OcpSettings":
        """Settings from a (validated) config mapping; missing keys keep their defaults."""
        d = dict(d or {})
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"ocp: unknown setting(s) {sorted(unknown)}; expected some of {sorted(known)}")
        s = cls()
        for k, v in d.items():
            if k in ("sigma", "ipopt", "ipopt_warm", "codegen", "continuation", "refinement"):
                merged = dict(getattr(s, k))
                if k == "continuation" and "ipopt" in (v or {}):
                    v = dict(v, ipopt={**merged["ipopt"], **(v["ipopt"] or {})})
                merged.update(v or {})
                v = merged
            setattr(s, k, v)
        c = s.continuation
        if float(c["min_step"]) > float(c["initial_step"]):
            raise ValueError(f"ocp.continuation.min_step = {c['min_step']}: expected at most "
                             f"ocp.continuation.initial_step = {c['initial_step']}")
        return s

    def sigma_of(self, name: str) -> float:
        """Tracking sigma of a tracked coordinate in internal units (m or rad)."""
        import math
        if name in ("hip_x", "hip_y"):
            return float(self.sigma[name])
        key = name.split("_")[0]
        return math.radians(float(self.sigma[key]))

    def corrector_options(self) -> dict:
        """IPOPT options of the continuation's corrector: OP_per's warm-start options with
        ``continuation.ipopt`` merged over them."""
        return self.ipopt_options(True, warm=True) | dict(self.continuation.get("ipopt") or {})

    def ipopt_options(self, perturbed: bool = False, warm: bool = False) -> dict:
        """IPOPT options for OP_ref, or for OP_per (OP_ref's with the ``ipopt_per`` overrides,
        and with ``ipopt_warm`` when warm-started from OP_per(0)'s primal-dual solution)."""
        opts = dict(self.ipopt)
        if perturbed:
            opts.update(self.ipopt_per)
        if warm:
            opts.update(self.ipopt_warm)
        return opts


def same_base_problem(a: OcpSettings, b: OcpSettings) -> bool:
    """True when settings ``a`` and ``b`` define the same OP_per(0) solve (every field equal except
    the solve-path-only ones, :data:`SOLVE_PATH_ONLY`), so one's stored OP_per(0) solution and
    sensitivity serve the other. Compared as canonical JSON (tuples and lists alike)."""
    import json

    def key(s: OcpSettings) -> str:
        return json.dumps({k: v for k, v in s.__dict__.items() if k not in SOLVE_PATH_ONLY}, sort_keys=True,
                          default=str)
    return key(a) == key(b)
