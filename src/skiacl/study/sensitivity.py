"""Sensitivity of the unperturbed predicted landing's peak ACL force to the [estimate] parameters.

For each parameter, a low and a high value from its source's range or its [estimate] reason
(:data:`DEFAULT_SPECS`, all in the units of config/model.yaml). Parameters of the ACL model do not
enter the optimal-control problem (the ACL force is computed from the solution), so for them the
stored OP_per(0) trajectory is re-evaluated; every other parameter changes the dynamics, so
OP_per(0) is solved again (from the same OP_ref state at t1, with its warm start), one solve per
value. The result per parameter: the larger of the two knees' peak ACL forces (N, from IGC on) at
the low and the high value, beside the baseline; :func:`skiacl.figures.sensitivity.fig_tornado`
draws them.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ..model import SkierModel
from ..ocp.analysis import analyse
from ..ocp.collocation import Mesh
from ..ocp.perturbed import solve_base


@dataclass(frozen=True)
class ParamSpec:
    """One parameter varied: dotted key in the model parameters, low and high value, its unit,
    why this range, and whether it changes the dynamics (needs a re-solve)."""

    key: str
    low: object
    high: object
    unit: str
    basis: str
    resolve: bool = True


# "spec" in a basis: the ranges each [estimate] was chosen in, docs/method/estimates.md (as in
# config/model.yaml's sources)
DEFAULT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("acl.tibial_slope", 5.0, 11.0, "deg", "8.2 +- 2.8 deg on radiographs (Hudek 2009)", False),
    ParamSpec("acl.slope_compression", "net", "none", "-", "the other two forms of the slope term", False),
    ParamSpec("acl.acl_elevation_angle.table.0.angle", 45.0, 55.0, "deg", "spec: 45-55 deg near extension", False),
    ParamSpec("acl.acl_elevation_angle.table.1.angle", 25.0, 35.0, "deg", "[estimate] +-5 deg about 30 deg at 90 deg", False),
    ParamSpec("acl.hamstring_angle.table.1.angle", 50.0, 70.0, "deg", "spec: 50-70 deg at 90 deg", False),
    ParamSpec("acl.gastrocnemius_angle.table.0.angle", 5.0, 15.0, "deg", "[estimate] +-5 deg", False),
    ParamSpec("acl.patellar_tendon_ratio.table.3.ratio", 0.6, 0.7, "1", "spec: 0.6-0.7 at 90 deg", False),
    ParamSpec("muscle_common.fmax_scale", 0.9, 1.2, "1", "1.2 = body-mass scaling 90/75 kg; 0.9 = 10 % weaker"),
    ParamSpec("muscle_common.damping", 0.001, 0.03, "fmax/(lceopt/s)", "gait2d 0.001 to 3x the default 0.01"),
    ParamSpec("muscle_common.umax", 0.04, 0.05, "1", "gait2d manual 0.04, gait2dc_par.xls 0.05"),
    ParamSpec("muscle_common.vmax", 10.0, 12.0, "lceopt/s", "gait2d manual 10, gait2dc 12"),
    ParamSpec("boot.stiffness_forward", 300.0, 1000.0, "N m/rad", "spec range 300-1000"),
    ParamSpec("boot.stiffness_rearward", 2000.0, 10000.0, "N m/rad", "spec range 2000-10000 (Eberle et al. 2017 varied it)"),
    ParamSpec("boot.neutral_angle", 13.0, 17.0, "deg", "race boot shaft forward lean 13-17 deg"),
    ParamSpec("snow.stiffness", 10000.0, 100000.0, "N/m", "spec range 1e4-1e5 N/m per point"),
    ParamSpec("snow.damping", 0.15, 0.6, "s/m", "[estimate] half to twice the default"),
    ParamSpec("snow.friction", 0.02, 0.1, "1", "spec range 0.02-0.1"),
)


def peak_of(model, t: np.ndarray, X: np.ndarray, touchdown_threshold: float) -> dict:
    """Peak ACL force per knee (N) from IGC on, its time after IGC (s) and the IGC time (s)."""
    an = analyse(model, Mesh(float(t[0]), np.diff(t)), X, touchdown_threshold)
    return {"r": float(an.peak_acl[0]), "l": float(an.peak_acl[1]), "max": float(np.max(an.peak_acl)),
            "touchdown_s": float(an.touchdown)}


def run_sensitivity(cfg: Mapping, ref, specs: Sequence[ParamSpec] = DEFAULT_SPECS,
                    log: Callable[[str], None] = print) -> dict:
    """Vary each parameter of ``specs`` at its low and high value (see the module docstring).
    ``cfg``: the validated study config; ``ref``: the solved reference with its OP_per(0)."""
    overrides = dict(cfg["model_overrides"])
    base_model = SkierModel.from_config(cfg["model_parameters"], overrides)
    s = ref.settings
    if ref.base is None:
        raise ValueError(f"the reference has no OP_per(0) ({ref.base_failure}); sensitivity needs it")
    t = ref.record.t[ref.k1:]
    base = peak_of(base_model, t, ref.base.X, s.touchdown_threshold)
    log(f"baseline OP_per(0): peak ACL R {base['r']:.0f} N, L {base['l']:.0f} N")
    rows = []
    for spec in specs:
        row = {"key": spec.key, "unit": spec.unit, "basis": spec.basis, "resolved": spec.resolve}
        for label, value in (("low", spec.low), ("high", spec.high)):
            t0 = time.process_time()
            model = SkierModel.from_config(cfg["model_parameters"], {**overrides, spec.key: value})
            entry = {"value": value}
            if spec.resolve:
                try:
                    b = solve_base(model, ref, s, log=lambda m: None)
                    entry.update(status=b.status, iterations=int(b.iterations), j2=float(b.objective),
                                 **peak_of(model, t, b.X, s.touchdown_threshold))
                except RuntimeError as exc:
                    entry.update(status="failed", error=str(exc)[:300])
            else:
                entry.update(status="re-evaluated", **peak_of(model, t, ref.base.X, s.touchdown_threshold))
            entry["cpu_seconds"] = time.process_time() - t0
            row[label] = entry
            log(f"{spec.key} = {value}: {entry.get('status')}, peak ACL max {entry.get('max', float('nan')):.0f} N "
                f"({entry['cpu_seconds']:.1f} s CPU)")
        lo, hi = row["low"].get("max", np.nan), row["high"].get("max", np.nan)
        row["swing_n"] = float(np.nanmax([abs(lo - base["max"]), abs(hi - base["max"])]))
        rows.append(row)
    rows.sort(key=lambda r: -r["swing_n"] if np.isfinite(r["swing_n"]) else 0.0)
    return {"baseline": base, "parameters": rows, "mesh_step_s": float(np.max(np.diff(t))),
            "threshold_n": float(cfg["study"]["threshold"])}
