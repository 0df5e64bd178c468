"""Sagittal-plane data-driven estimate of the ACL tensile force.

Structure of Kernozek & Ragan (2008), Laughlin et al. (2011) and Weinhandl et al. (2013, 2014):
the anterior shear on the tibia is the sum of the patellar tendon, gastrocnemius and hamstring
force components perpendicular to the tibial axis, the shear of the net joint reaction force, and
the anterior component of the tibiofemoral compression on the posteriorly sloped plateau; the ACL
carries that shear along its line of action at elevation angle alpha_ACL:

    S = F_PT sin a_PT + F_GAS sin a_G - F_HAM sin a_H + S_net + s(C) sin(beta)
    F_ACL = s(S) / cos(a_ACL)

with F_PT = r(theta) F_Q, C the compression (net joint compression plus the muscles' axial
components) and s the smooth positive part (so compression never pulls, and a posterior shear is
carried by the PCL, not the ACL). The net joint force comes from the multibody model, whose muscles
act as joint moments; muscle forces therefore enter only through the terms above, never twice.
Angle functions of knee flexion theta are least-squares polynomials through configured tables.

Signs (statics of the tibia): every shear term is a load that pushes or pulls the tibia anteriorly
relative to the femur; the ACL balances it by pulling the tibia posteriorly. ``S_net`` is the
anterior load from the ground, gravity and inertia transmitted through the shank, i.e. MINUS the
femur's net joint force on the tibia (which contains the ligament forces). The femur's force
itself must not be added: with the shank inclined forward under a normal ground force it points
anteriorly (it is what the PCL and the plateau supply) and would be counted as ACL load.

Sources for the structure and numbers: config/model.yaml, section ``acl``, and docs/parameters.md.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .smooth import spos


def fit_polynomial(table: list[dict], x_key: str, y_key: str, degree: int) -> np.ndarray:
    """Least-squares polynomial coefficients (highest power first) through a table's rows."""
    x = np.array([r[x_key] for r in table], dtype=float)
    y = np.array([r[y_key] for r in table], dtype=float)
    return np.polyfit(x, y, degree)


def polyval(coeffs: np.ndarray, x):
    """Horner evaluation that works on casadi symbols and floats."""
    out = 0.0
    for c in coeffs:
        out = out * x + float(c)
    return out


@dataclass(frozen=True)
class AclParams:
    """Fitted angle functions (degrees in, degrees or ratio out) and constants."""

    pt_angle: np.ndarray
    pt_ratio: np.ndarray
    ham_angle: np.ndarray
    gas_angle: np.ndarray
    acl_angle: np.ndarray
    tibial_slope: float  # rad
    smoothing: float  # N
    muscle_compression: bool = True  # muscles' axial force components enter the slope term
    slope_term: bool = True  # False: no tibial-slope term (slope_compression: none)

    @classmethod
    def from_params(cls, p: dict) -> "AclParams":
        """Fit the polynomial angle functions from the ``acl`` section of the model parameters."""
        def fit(name, ykey):
            sec = p[name]
            return fit_polynomial(sec["table"], "knee", ykey, int(sec["degree"]))
        return cls(fit("patellar_tendon_angle", "angle"), fit("patellar_tendon_ratio", "ratio"),
                   fit("hamstring_angle", "angle"), fit("gastrocnemius_angle", "angle"),
                   fit("acl_elevation_angle", "angle"), np.radians(p["tibial_slope"]),
                   float(p["force_smoothing"]), p.get("slope_compression", "contact") == "contact",
                   p.get("slope_compression", "contact") != "none")


#: Rows of :func:`acl_terms` / ``SkierModel.acl_decomposition`` (per knee), in this order.
#: Shear terms (N, anterior tibial shear +, along the tibial plateau) sum exactly to ``shear``;
#: ``acl`` = s(shear) / cos(alpha_ACL). Then the inputs and angles that explain them.
TERM_NAMES = ("pt_shear", "gas_shear", "ham_shear", "net_shear", "slope_shear", "shear", "acl",
              "compression", "net_compression", "knee_flexion", "f_quad", "f_pt", "f_ham", "f_gas",
              "pt_angle", "acl_angle")
SHEAR_TERMS = TERM_NAMES[:5]


def acl_terms(theta, f_quad, f_ham, f_gas, shear_net, comp_net, p: AclParams) -> dict:
    """Every term of the sagittal ACL model, as a dict keyed by :data:`TERM_NAMES`.

    Inputs as :func:`acl_force`. Shear terms in N (anterior shear of the tibia +): patellar
    tendon ``F_PT sin a_PT``, gastrocnemius ``F_GAS sin a_G``, hamstrings ``-F_HAM sin a_H``, net
    joint reaction ``S_net`` and tibial slope ``s(C) sin(beta)``; ``compression`` C (N), knee
    flexion (deg), muscle forces (N), patellar-tendon and ACL elevation angles (deg).
    """
    deg = theta * 180.0 / np.pi
    rad = np.pi / 180.0
    a_pt = polyval(p.pt_angle, deg) * rad
    a_h = polyval(p.ham_angle, deg) * rad
    a_g = polyval(p.gas_angle, deg) * rad
    a_acl = polyval(p.acl_angle, deg) * rad
    f_pt = polyval(p.pt_ratio, deg) * f_quad
    pt = f_pt * ca.sin(a_pt)
    gas = f_gas * ca.sin(a_g)
    ham = -f_ham * ca.sin(a_h)
    comp = comp_net
    if p.muscle_compression:
        comp = comp + f_pt * ca.cos(a_pt) + f_ham * ca.cos(a_h) + f_gas * ca.cos(a_g)
    slope = spos(comp, p.smoothing) * np.sin(p.tibial_slope) if p.slope_term else 0.0 * comp
    shear = pt + gas + ham + shear_net + slope
    return dict(pt_shear=pt, gas_shear=gas, ham_shear=ham, net_shear=shear_net, slope_shear=slope,
                shear=shear, acl=spos(shear, p.smoothing) / ca.cos(a_acl), compression=comp,
                net_compression=comp_net, knee_flexion=deg, f_quad=f_quad, f_pt=f_pt, f_ham=f_ham,
                f_gas=f_gas, pt_angle=a_pt / rad, acl_angle=a_acl / rad)


def acl_force(theta, f_quad, f_ham, f_gas, shear_net, comp_net, p: AclParams):
    """ACL tensile force (N).

    ``theta``: knee flexion (rad, flexion +); muscle forces (N, tension +); ``shear_net``: the
    anterior shear load on the tibia from everything but the knee's own structures and the
    muscles, i.e. MINUS the net joint reaction force of the femur on the tibia along the tibia's
    anterior axis (N; the ACL resists anterior loads by pulling the tibia posteriorly);
    ``comp_net``: the net joint reaction's component pressing the tibia distally (compression +, N).
    """
    return acl_terms(theta, f_quad, f_ham, f_gas, shear_net, comp_net, p)["acl"]


def decompose(terms: np.ndarray) -> dict:
    """Named time series from ``SkierModel.acl_decomposition`` evaluated over K samples.

    ``terms``: array (len(TERM_NAMES), 2 K) as returned by the mapped casadi function (each
    sample's two knee columns side by side). Returns {"r": {name: (K,)}, "l": {...}}; for each
    knee, ``contribution_<term>`` (N of ACL force) = shear term / cos(alpha_ACL), which sum to
    shear / cos(alpha_ACL) (equal to ``acl`` up to the smoothing width while the shear is
    anterior).
    """
    terms = np.asarray(terms, dtype=float)
    out = {}
    for k, side in enumerate(("r", "l")):
        cols = terms[:, k::2]
        d = {name: cols[i] for i, name in enumerate(TERM_NAMES)}
        c = np.cos(np.radians(d["acl_angle"]))
        for name in SHEAR_TERMS:
            d[f"contribution_{name}"] = d[name] / c
        out[side] = d
    return out


def trajectory_terms(model, t: np.ndarray, X: np.ndarray) -> dict:
    """ACL-model terms of a collocation trajectory at its interval midpoints.

    ``model``: a :class:`skiacl.model.SkierModel`; ``t`` node times (s, N+1); ``X`` node states
    (nx, N+1). Accelerations are the midpoint rule's finite differences, as in the OCP. Returns
    :func:`decompose`'s dict plus ``"t"``: the midpoint times (s).
    """
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    h = np.diff(t)
    Xm = 0.5 * (X[:, :-1] + X[:, 1:])
    Xd = (X[:, 1:] - X[:, :-1]) / h[None, :]
    out = decompose(np.array(model.acl_decomposition.map(h.size)(Xm, Xd)))
    out["t"] = 0.5 * (t[:-1] + t[1:])
    return out


def peak_breakdown(series: dict, side: str, t_from: float = -np.inf) -> dict:
    """Every term of one knee (``"r"``/``"l"``) at its peak ACL force from ``t_from`` (s) on.

    ``series``: output of :func:`trajectory_terms`. Returns {"time": s, name: value, ...}.
    """
    d = series[side]
    mask = series["t"] >= t_from
    if not mask.any():
        mask = np.ones_like(series["t"], dtype=bool)
    k = int(np.argmax(np.where(mask, d["acl"], -np.inf)))
    out = {"time": float(series["t"][k])}
    out.update({name: float(v[k]) for name, v in d.items()})
    return out
