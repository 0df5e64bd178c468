"""Direct collocation of the implicit dynamics with the implicit midpoint rule.

On a uniform mesh t_0 < ... < t_N with step h, states x_k live on the nodes and excitations u_k
on the intervals; the dynamics become the algebraic constraints

    I((x_k + x_{k+1})/2, (x_{k+1} - x_k)/h, u_k) = 0,   k = 0..N-1,

with I the model's implicit residual. The whole NLP is built as one expanded CasADi SX graph,
so IPOPT receives exact sparse first and second derivatives. Decision variables are scaled
per state (x = S z); boundary conditions are bounds on z, so one built solver serves every
problem of the same structure (OP_per for all landings) with only bounds and guesses changing.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model import SkierModel
from .stagecode import nlp_derivatives


@dataclass
class Mesh:
    """Collocation mesh: nodes t0 < t1 < ... < tN with interval lengths ``steps`` (s).

    Uniform meshes come from :meth:`uniform`; :meth:`graded` refines a window (around touchdown,
    where the skis hit the snow at ~5 m/s and the unsprung foot-boot-ski mass decelerates within
    ~10-20 ms) and keeps the coarse step elsewhere.
    """

    t0: float
    steps: np.ndarray

    @classmethod
    def uniform(cls, t0: float, h: float, n: int) -> "Mesh":
        """``n`` intervals of ``h`` seconds from ``t0``."""
        return cls(float(t0), np.full(int(n), float(h)))

    @classmethod
    def graded(cls, t0: float, t_end: float, coarse: float, fine: float | None = None,
               fine_from: float | None = None, fine_to: float | None = None) -> "Mesh":
        """Coarse step ``coarse`` on [t0, t_end] with step ``fine`` on [fine_from, fine_to];
        each part is divided into a whole number of equal intervals."""
        if fine is None or fine >= coarse or fine_from is None or fine_to is None:
            n = max(1, int(round((t_end - t0) / coarse)))
            return cls.uniform(t0, (t_end - t0) / n, n)
        a, b = max(t0, fine_from), min(t_end, fine_to)
        parts = []
        for lo, hi, h in ((t0, a, coarse), (a, b, fine), (b, t_end, coarse)):
            if hi - lo > 1e-12:
                n = max(1, int(round((hi - lo) / h)))
                parts.append(np.full(n, (hi - lo) / n))
        return cls(float(t0), np.concatenate(parts))

    @property
    def n(self) -> int:
        """Number of intervals."""
        return int(len(self.steps))

    @property
    def nodes(self) -> np.ndarray:
        """Node times (s)."""
        return self.t0 + np.concatenate([[0.0], np.cumsum(self.steps)])

    @property
    def midpoints(self) -> np.ndarray:
        """Interval midpoint times (s)."""
        return self.nodes[:-1] + 0.5 * self.steps

    @property
    def duration(self) -> float:
        """T - t0 (s)."""
        return float(np.sum(self.steps))

    @property
    def weights(self) -> np.ndarray:
        """Quadrature weights h_k / (T - t0) of the midpoint rule (sum to 1)."""
        return self.steps / self.duration

    def sub(self, k: int) -> "Mesh":
        """The mesh from node ``k`` to the end."""
        return Mesh(float(self.nodes[k]), self.steps[k:].copy())

    def describe(self) -> str:
        """Short text: interval count and step range."""
        return (f"{self.n} intervals of {self.steps.min() * 1e3:.2f}-{self.steps.max() * 1e3:.2f} ms "
                f"on [{self.t0:.3f}, {self.nodes[-1]:.3f}] s")


def midpoint_derivatives(X, mesh: Mesh):
    """Midpoint states and finite-difference derivatives of node states X (nx, N+1)."""
    if isinstance(X, np.ndarray):
        return 0.5 * (X[:, :-1] + X[:, 1:]), (X[:, 1:] - X[:, :-1]) / mesh.steps[None, :]
    inv_h = ca.DM(1.0 / mesh.steps).T
    return 0.5 * (X[:, :-1] + X[:, 1:]), (X[:, 1:] - X[:, :-1]) * ca.repmat(inv_h, X.shape[0], 1)


def state_scale(model: SkierModel) -> np.ndarray:
    """Typical magnitude of each state, used to scale decision variables to order one."""
    nq, nm = model.nq, model.nmus
    s = np.ones(model.nx)
    s[0] = 10.0  # hip_x travels ~ 10 m in a landing at racing speed
    s[1] = 1.0
    s[2:nq] = 0.5
    s[nq] = 25.0
    s[nq + 1] = 5.0
    s[nq + 2:2 * nq] = 5.0
    s[2 * nq:2 * nq + nm] = [m.lceopt for m in model.muscles]
    s[2 * nq + nm:] = 1.0
    return s


def default_bounds(model: SkierModel, margin_deg: float = 10.0, lce_range=(0.1, 2.0),
                   ski_hinge_deg: float = 30.0, a_min: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Physiological guard bounds on states and on excitations.

    Joint angles: the configured range of motion widened by ``margin_deg`` (the passive limit
    springs act inside it); ski hinges: +-``ski_hinge_deg``; fibre lengths: ``lce_range`` x Lceopt;
    activations and excitations in [a_min, 1]. Returns (lower, upper) for x; u is [0, 1].
    """
    nq, nm = model.nq, model.nmus
    lo = np.full(model.nx, -np.inf)
    hi = np.full(model.nx, np.inf)
    jt = model.params["joints"]
    for leg in model.legs:
        for name, qi in (("hip", leg.q_hip), ("knee", leg.q_knee), ("ankle", leg.q_ankle)):
            lo[qi] = np.radians(jt[f"{name}_min"] - margin_deg)
            hi[qi] = np.radians(jt[f"{name}_max"] + margin_deg)
        for qi in leg.q_ski:
            lo[qi], hi[qi] = -np.radians(ski_hinge_deg), np.radians(ski_hinge_deg)
    lo[1] = -0.2  # hip never below 0.2 m under the snow surface
    lo[2], hi[2] = -np.pi / 2, np.pi / 2
    lceopt = np.array([m.lceopt for m in model.muscles])
    lo[2 * nq:2 * nq + nm] = lce_range[0] * lceopt
    hi[2 * nq:2 * nq + nm] = lce_range[1] * lceopt
    lo[2 * nq + nm:] = a_min
    hi[2 * nq + nm:] = 1.0
    return lo, hi


@dataclass
class Transcription:
    """The NLP of one collocation problem and its IPOPT solver."""

    model: SkierModel
    mesh: Mesh
    scale: np.ndarray
    solver: ca.Function
    nlp_g: ca.Function
    n_var: int
    n_con: int
    build_seconds: float
    objective_terms: ca.Function
    term_names: list = field(default_factory=list)
    options: dict = field(default_factory=dict)

    # -- packing -----------------------------------------------------------------------
    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Decision vector (scaled) from states (nx, N+1) and excitations (nu, N)."""
        Z = X / self.scale[:, None]
        return np.concatenate([Z.ravel(order="F"), U.ravel(order="F")])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (nx, N+1) and excitations (nu, N) from a decision vector."""
        m, n = self.model, self.mesh.n
        nxz = m.nx * (n + 1)
        X = np.asarray(z[:nxz]).reshape((m.nx, n + 1), order="F") * self.scale[:, None]
        U = np.asarray(z[nxz:]).reshape((m.nu, n), order="F")
        return X, U

    def bounds(self, x_lo: np.ndarray, x_hi: np.ndarray, u_lo=0.0, u_hi=1.0) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds from per-node state bounds (nx,) or (nx, N+1) and excitation bounds."""
        m, n = self.model, self.mesh.n
        xl = np.broadcast_to(np.asarray(x_lo, float).reshape(m.nx, -1), (m.nx, n + 1))
        xh = np.broadcast_to(np.asarray(x_hi, float).reshape(m.nx, -1), (m.nx, n + 1))
        ul = np.full((m.nu, n), u_lo)
        uh = np.full((m.nu, n), u_hi)
        return self.pack(xl, ul), self.pack(xh, uh)

    def solve(self, z0: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, p: np.ndarray | None = None,
              lam_x0=None, lam_g0=None) -> dict:
        """Run IPOPT; returns dict with z, f, stats, wall time, multipliers."""
        args = dict(x0=z0, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        if p is not None:
            args["p"] = p
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        t0 = time.perf_counter()
        sol = self.solver(**args)
        wall = time.perf_counter() - t0
        stats = dict(self.solver.stats())
        return dict(z=np.array(sol["x"]).ravel(), f=float(sol["f"]), lam_x=np.array(sol["lam_x"]).ravel(),
                    lam_g=np.array(sol["lam_g"]).ravel(), stats=stats, wall=wall)


def build_transcription(model: SkierModel, mesh: Mesh, objective, n_param: int = 0,
                        ipopt_options: dict | None = None, scale: np.ndarray | None = None,
                        derivatives: str = "sx", codegen: dict | None = None, log=print,
                        equal_pairs: list | None = None) -> Transcription:
    """Build the midpoint-rule NLP and its IPOPT solver.

    ``objective(X, U, P, mesh) -> (total, terms)`` builds the cost from symbolic states (nx, N+1),
    excitations (nu, N) and parameters P; ``terms`` is a list of named SX terms reported after the
    solve. ``ipopt_options`` are passed as ``ipopt.<key>``. ``model`` needs only ``nx``, ``nu`` and
    an implicit ``residual(x, xdot, u)`` casadi Function when ``scale`` (per-state variable
    scale, default :func:`state_scale`) is given, so other implicit models can use the engine.

    ``derivatives``: ``"sx"`` lets CasADi derive the constraint Jacobian and Lagrangian Hessian of
    the whole expanded graph (evaluated by its virtual machine); ``"compiled"`` uses one interval's
    derivatives compiled to C and mapped over the mesh (:mod:`skiacl.ocp.stagecode`; ``codegen``
    gives ``cache_dir``, ``compiler`` and ``flags``). Both give the same NLP.

    ``equal_pairs``: optional list of ((row, node), (row, node)) state pairs constrained equal,
    X[row, node] = X[row2, node2] (extra linear equality rows after the dynamics' rows; the same
    row on two nodes has the same scale, so the scaled rows are exact), e.g. a muscle state held
    constant over the first interval (steady state at t0).
    """
    t0 = time.perf_counter()
    n = mesh.n
    scale = state_scale(model) if scale is None else np.asarray(scale, float)
    Zx = ca.SX.sym("zx", model.nx, n + 1)
    U = ca.SX.sym("u", model.nu, n)
    P = ca.SX.sym("p", n_param)
    X = Zx * ca.repmat(ca.DM(scale), 1, n + 1)
    Xm, Xd = midpoint_derivatives(X, mesh)
    R = model.residual.map(n)(Xm, Xd, U)
    g = ca.vec(R)
    n_dyn = int(g.numel())
    A = None
    if equal_pairs:
        nz_all = model.nx * (n + 1) + model.nu * n
        rows, cols, vals = [], [], []
        for e, ((r1, k1), (r2, k2)) in enumerate(equal_pairs):
            rows += [e, e]
            cols += [k1 * model.nx + r1, k2 * model.nx + r2]
            vals += [1.0 / scale[r2] * scale[r1], -1.0]
        # scaled: scale[r1] z1 - scale[r2] z2 = 0, divided by scale[r2]
        A = ca.DM.triplet(rows, cols, ca.DM(vals), len(equal_pairs), nz_all)
    total, terms = objective(X, U, P, mesh)
    z = ca.vertcat(ca.vec(Zx), ca.vec(U))
    if A is not None:
        g = ca.vertcat(g, ca.mtimes(A, z))
    opts = {"ipopt." + k: v for k, v in (ipopt_options or {}).items()}
    opts.setdefault("print_time", False)
    if derivatives == "compiled":
        hf = ca.Function("objective_hessian", [z, P], [ca.triu(ca.hessian(total, z)[0])])
        der = nlp_derivatives(model.residual, model.nx, model.nu, scale, mesh.steps, hf, n_param,
                              log=log, linear_rows=A, **(codegen or {}))
        opts["jac_g"] = der.jac_g
        opts["hess_lag"] = der.hess_lag
    elif derivatives != "sx":
        raise ValueError(f"derivatives must be 'sx' or 'compiled', got {derivatives!r}")
    nlp = {"x": z, "f": total, "g": g, "p": P}
    solver = ca.nlpsol("solver", "ipopt", nlp, opts)
    nlp_g = ca.Function("nlp_g", [z], [g])
    obj_terms = ca.Function("objective_terms", [z, P], [ca.vertcat(*[t for _, t in terms])])
    return Transcription(model, mesh, scale, solver, nlp_g, int(z.numel()), int(g.numel()),
                         time.perf_counter() - t0, obj_terms, [name for name, _ in terms],
                         dict(ipopt_options or {}))


def max_dynamics_violation(model: SkierModel, mesh: Mesh, X: np.ndarray, U: np.ndarray) -> float:
    """Largest |I(x_mid, xdot, u)| over the mesh, re-evaluated independently of the solver
    (scaled units: Fmax for muscles, body weight for forces)."""
    Xm, Xd = midpoint_derivatives(X, mesh)
    R = np.array(model.residual.map(mesh.n)(Xm, Xd, U))
    return float(np.max(np.abs(R)))
