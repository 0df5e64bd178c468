"""Settings of the optimal-control problems OP_ref and OP_per (the study config's ``ocp`` section).

The defaults are the schema's (config/schema/config.schema.yaml, where their reasoning is
documented); this module holds them as typed values, plus the IPOPT options the config's are merged over.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from ..config import STOP_RULE_KEYS, STUDY_SCHEMA_FILE, section_defaults

# settings that change how OP_per(eps) is solved but not the problem OP_per(0) (nor its solution)
SOLVE_PATH_ONLY = ("per_guess", "warm_start_from", "homotopy_steps", "ipopt_warm", "extra_starts", "continuation")

POSTURE = ("trunk", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
TRACKED = ("hip_x", "hip_y") + POSTURE


#: The ``ocp`` section's defaults as config/schema/config.schema.yaml fills them in (read once).
SCHEMA_DEFAULTS = section_defaults(STUDY_SCHEMA_FILE, "ocp")

#: IPOPT options that ``ocp.ipopt`` is merged over. mu_init 1e-3 instead of IPOPT's 0.1: the
#: initial guess is close to feasible, and a large initial barrier pushes it away.
IPOPT_BASE = {"tol": 1e-6, "constr_viol_tol": 1e-6, "acceptable_tol": 1e-4, "max_iter": 3000, "mu_init": 1e-3,
              "linear_solver": "mumps", "mumps_permuting_scaling": 0, "mumps_pivot_order": 2, "print_level": 0}

#: IPOPT options that ``ocp.ipopt_per`` is merged over (OP_per(0) and every OP_per solve): MUMPS
#: with METIS's nested-dissection ordering (5) instead of AMF (2). On landings 0-29 of the default
#: study, level 0 and refinement, in one run: 0.77x the CPU (90 against 108 ms per iteration,
#: 7 % fewer iterations), and OP_per(0)'s optimum 22 % lower in J2, the landings' lower on 25 of
#: 30 (bench/ipopt_levers.py, bench/results/ipopt_levers.json).
IPOPT_PER_BASE = {"mumps_pivot_order": 5}

#: IPOPT options that ``ocp.ipopt_warm`` is merged over, used when OP_per(eps) starts from the
#: solved OP_per(0) with its multipliers: start on a small barrier and keep the warm start's
#: primal and dual values where they are.
IPOPT_WARM_BASE = {"warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-6,
                   "warm_start_bound_frac": 1e-6, "warm_start_slack_bound_push": 1e-6,
                   "warm_start_slack_bound_frac": 1e-6, "warm_start_mult_bound_push": 1e-6}


def _schema(key: str, base: Mapping[str, Any] | None = None) -> Any:
    """The dataclass field of ``ocp.<key>`` with the schema's default (merged over ``base``);
    mutable defaults are copied for each instance."""
    value = SCHEMA_DEFAULTS[key] if base is None else {**base, **SCHEMA_DEFAULTS[key]}
    if isinstance(value, (dict, list)):
        return field(default_factory=lambda: copy.deepcopy(value))
    return field(default=value)


@dataclass
class OcpSettings:
    """Mesh, objective weights, boundary-condition choices and solver options.

    Units: seconds, metres, degrees (sigma for angles), newtons.
    """

    mesh_step: float = _schema("mesh_step")
    mesh_fine_step: float | None = _schema("mesh_fine_step")
    mesh_fine_window: list = _schema("mesh_fine_window")
    reference_after_touchdown: float = _schema("reference_after_touchdown")
    reference_before_touchdown: float | None = _schema("reference_before_touchdown")
    sigma: dict = _schema("sigma")
    w_mus: float = _schema("w_mus")
    touchdown_threshold: float = _schema("touchdown_threshold")
    t1_before_touchdown: float = _schema("t1_before_touchdown")
    t1_alignment: str = _schema("t1_alignment")
    t1_alignment_tolerance: float = _schema("t1_alignment_tolerance")
    fix_velocities_at_t1: bool = _schema("fix_velocities_at_t1")
    fix_ski_shape_at_t1: bool = _schema("fix_ski_shape_at_t1")
    fix_muscle_states_at_t1: bool = _schema("fix_muscle_states_at_t1")
    match_muscle_states_at_t1: bool = _schema("match_muscle_states_at_t1")
    homotopy_steps: int = _schema("homotopy_steps")
    per_guess: str = _schema("per_guess")
    warm_start_from: str = _schema("warm_start_from")
    guess_cutoff_hz: float = _schema("guess_cutoff_hz")
    straight_skis_at_start: bool = True  # not a config key: OP_ref's skis start straight
    reference_initial_velocity: str = _schema("reference_initial_velocity")
    reference_muscle_steady_start: bool = _schema("reference_muscle_steady_start")
    ipopt: dict = _schema("ipopt", IPOPT_BASE)
    ipopt_per: dict = _schema("ipopt_per", IPOPT_PER_BASE)
    ipopt_warm: dict = _schema("ipopt_warm", IPOPT_WARM_BASE)
    derivatives: str = _schema("derivatives")
    extra_starts: list = _schema("extra_starts")
    base_starts: list = _schema("base_starts")
    continuation: dict = _schema("continuation")
    codegen: dict = _schema("codegen")
    refinement: dict = _schema("refinement")  # skiacl.ocp.refine.RefinementSettings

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
            if k in ("sigma", "ipopt", "ipopt_per", "ipopt_warm", "codegen", "continuation", "refinement"):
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
    the solve-path-only ones, :data:`SOLVE_PATH_ONLY`, and the refinement's stop rule,
    :data:`STOP_RULE_KEYS`), so one's stored OP_per(0) solution and
    sensitivity serve the other. Compared as canonical JSON (tuples and lists alike)."""
    import json

    def key(s: OcpSettings) -> str:
        d = {k: v for k, v in s.__dict__.items() if k not in SOLVE_PATH_ONLY}
        d["refinement"] = {k: v for k, v in dict(d.get("refinement") or {}).items() if k not in STOP_RULE_KEYS}
        return json.dumps(d, sort_keys=True, default=str)
    return key(a) == key(b)
