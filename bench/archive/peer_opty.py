"""Peer check (issue 5): one shared optimal-control problem solved by opty and by our transcription.

The problem: a planar 3-link pendulum (uniform rods, hinged to the ground, a torque motor at every
joint) moves from hanging at rest to a bent pose at rest (``--problem point-to-point``, default; or
swings up to upright, ``--problem swing-up``) in a fixed time; minimise the integral of the
squared joint torques. The equations of motion are derived once with sympy.physics.mechanics
(KanesMethod) and given to both engines as the same implicit residual

    I(x, xdot) = [qdot - v; M(q) vdot - f(q, v, T)] = 0,   x = (q, v), torques T.

opty (csu-hmc/opty) receives the sympy expressions; our engine
(``skiacl.ocp.collocation.build_transcription``) receives the same expressions converted to a
CasADi SX Function, checked numerically against the sympy ones at random states.

Same NLP in both: N nodes, step h = duration / (N - 1), the midpoint rule (opty's
``integration_method='midpoint'``), states *and torques* on the nodes with the torques averaged
over each interval as opty does (ours: the torques are appended to our state vector with no
dynamics row of their own, so our midpoint rule averages them the same way; no excitations on the
intervals), objective h * sum_i w_i |T_i|^2 with trapezoid weights w = (1/2, 1, ..., 1, 1/2)
(our own objective and exact gradient for opty, identical formula; opty's
``utils.create_objective_function`` is not used), the same bounds on angles and torques, the same
initial guess (angles linear in time, velocities and torques zero), the same IPOPT options, no
variable scaling. The only formal difference: the boundary conditions (both end states) are
opty's ``instance_constraints`` (linear equality constraints, opty's mechanism) and fixed bounds
for us (lbx = ubx, our mechanism, which IPOPT removes from the problem); the optimum is the same.

Derivatives: opty gives IPOPT no Hessian (cyipopt then sets ``hessian_approximation =
limited-memory``), so the like-for-like comparison runs *both* with limited-memory (L-BFGS)
Hessians; our engine's own mode, the exact sparse Hessian, is reported alongside.

Timing: wall time of ``solve`` only (IPOPT's whole run, all function evaluations included);
building (sympy derivation, opty's Cython compilation, our SX graph and nlpsol) is reported
separately. Each solve is repeated ``--repeats`` times, the engines interleaved round by round so
that load from other processes on the machine hits both alike; medians are reported. One thread
everywhere (OMP/OpenBLAS/MKL pinned to 1 before numpy loads; opty ``parallel=False``).

IPOPT builds: our engine runs casadi's bundled IPOPT (3.14.x, MUMPS, casadi's OpenBLAS).
cyipopt has no binary wheel on our package index and is built from source by
``pip install -e .[bench]`` against the system IPOPT, which needs the Debian packages

    apt-get install -y coinor-libipopt-dev liblapack-dev libblas-dev pkg-config

(Debian 12: IPOPT 3.11.9 with MUMPS 5.5 and reference BLAS). A different IPOPT release and BLAS
would confound the comparison, so for the reported numbers cyipopt is rebuilt against casadi's
own IPOPT build (same library file for both engines):

    python bench/archive/peer_opty.py --write-casadi-ipopt-pc /tmp/casadi-ipopt-pc   # prints the pip line

The JSON records which libipopt each engine actually loaded. Results go under ``runs`` keyed by
problem and opty's IPOPT build, so a run per problem and per cyipopt build keeps them all
(``PYTHONPATH=<dir of a Debian-built cyipopt> python bench/archive/peer_opty.py`` runs opty on IPOPT 3.11.9).

    python bench/archive/peer_opty.py [--problem point-to-point|swing-up] [--nodes 50 200] [--repeats 5]
                              [--out bench/archive/results/peer_opty.json]
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_DYNAMIC"):
    os.environ[_v] = "1" if _v != "OMP_DYNAMIC" else "FALSE"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from importlib import metadata  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "bench"))  # benchio.py

N_LINKS = 3
MASS = 1.0        # kg per link
LENGTH = 0.5      # m per link
GRAVITY = 9.81    # m/s^2
DURATION = 1.5    # s (set by the problem below)
T_MAX = 50.0      # N m, |torque| bound at every joint (holding upright needs ~22 N m at the base)
Q_START = np.array([-np.pi / 2] + [0.0] * (N_LINKS - 1))  # hanging (link 1 angle from horizontal)
Q_END = np.array([-np.pi / 2 + 1.0, -0.5, 0.5])           # set by the problem below
# The shared problems (both start hanging at rest and end at rest): the default point-to-point move
# is one where every solver here (opty, ours with L-BFGS, ours with the exact Hessian) reaches the
# same local optimum at both mesh sizes, so all times compare like with like; the swing-up to
# upright is multimodal (the exact-Hessian solves stop at other local optima than the L-BFGS ones).
PROBLEMS = {"point-to-point": (np.array([-np.pi / 2 + 1.0, -0.5, 0.5]), 1.5),
            "swing-up": (np.array([np.pi / 2, 0.0, 0.0]), 2.0)}
Q_BOUND = 1.5 * np.pi                                     # |angle| bound (all joints)

IPOPT = {"tol": 1e-6, "constr_viol_tol": 1e-8, "mu_init": 1e-1, "linear_solver": "mumps",
         "max_iter": 3000, "print_level": 0, "sb": "yes"}
LBFGS = {"hessian_approximation": "limited-memory"}


# ---------------------------------------------------------------------------------------------
# equations of motion (sympy, once)
# ---------------------------------------------------------------------------------------------
def derive(n: int = N_LINKS):
    """KanesMethod EOM of the planar n-link pendulum with numeric parameters substituted.

    Returns dict with q, v, T (sympy dynamicsymbols), M (n x n), f (n x 1) such that
    M(q) v' = f(q, v, T), and the opty implicit EOM [q' - v; M v' - f]."""
    import sympy as sm
    import sympy.physics.mechanics as me

    q = me.dynamicsymbols(f"q1:{n + 1}")
    v = me.dynamicsymbols(f"v1:{n + 1}")
    T = me.dynamicsymbols(f"T1:{n + 1}")
    m, l, g = sm.symbols("m l g", positive=True)
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    frames, bodies, loads = [], [], []
    parent, joint = N, O
    for i in range(n):
        A = parent.orientnew(f"A{i + 1}", "Axis", (q[i], parent.z))
        A.set_ang_vel(parent, v[i] * parent.z)
        G = joint.locatenew(f"G{i + 1}", l / 2 * A.x)
        G.v2pt_theory(joint, N, A)
        P = joint.locatenew(f"P{i + 1}", l * A.x)
        P.v2pt_theory(joint, N, A)
        inertia = me.inertia(A, 0, 0, m * l ** 2 / 12)
        bodies.append(me.RigidBody(f"B{i + 1}", G, A, m, (inertia, G)))
        loads.append((G, -m * g * N.y))
        loads.append((A, T[i] * N.z))
        if i > 0:
            loads.append((frames[-1], -T[i] * N.z))
        frames.append(A)
        parent, joint = A, P
    kd = [qi.diff() - vi for qi, vi in zip(q, v)]
    kane = me.KanesMethod(N, q_ind=q, u_ind=v, kd_eqs=kd)
    kane.kanes_equations(bodies, loads)
    vals = {m: MASS, l: LENGTH, g: GRAVITY}
    M = sm.simplify(kane.mass_matrix.xreplace(vals))
    f = sm.simplify(kane.forcing.xreplace(vals))
    vd = sm.Matrix([vi.diff() for vi in v])
    eom = sm.Matrix.vstack(sm.Matrix(kd), M * vd - f)
    return dict(q=q, v=v, T=T, M=M, f=f, eom=eom, n=n)


def casadi_model(sym: dict):
    """Our engine's model: x = [q, v, T] on the nodes (nx = 3n, nu = 0) and the implicit residual
    [qdot - v; M(q) vdot - f(q, v, T)] as an SX Function, converted from the same sympy
    expressions (lambdify with casadi's sin/cos)."""
    import casadi as ca
    import sympy as sm

    n = sym["n"]
    qs, vs, Ts = (sm.symbols(f"{c}1:{n + 1}") for c in ("qq", "vv", "TT"))
    sub = {**dict(zip(sym["q"], qs)), **dict(zip(sym["v"], vs)), **dict(zip(sym["T"], Ts))}
    M = sym["M"].xreplace(sub)
    f = sym["f"].xreplace(sub)
    mods = [{"sin": ca.sin, "cos": ca.cos, "sqrt": ca.sqrt}, "math"]
    fM = sm.lambdify((qs, vs, Ts), list(M), modules=mods)
    ff = sm.lambdify((qs, vs, Ts), list(f), modules=mods)

    x = ca.SX.sym("x", 3 * n)
    xd = ca.SX.sym("xd", 3 * n)
    u = ca.SX.sym("u", 0)
    qx, vx, Tx = ([x[i] for i in range(k * n, (k + 1) * n)] for k in range(3))
    Mx = ca.reshape(ca.vertcat(*fM(qx, vx, Tx)), n, n).T
    fx = ca.vertcat(*ff(qx, vx, Tx))
    r = ca.vertcat(xd[:n] - x[n:2 * n], ca.mtimes(Mx, xd[n:2 * n]) - fx)

    class Model:
        nx, nu = 3 * n, 0
        residual = ca.Function("residual", [x, xd, u], [r])
        mass = ca.Function("M", [x], [Mx])
        forcing = ca.Function("f", [x], [fx])

    return Model()


def check_models(sym: dict, model, n_points: int = 20, seed: int = 0) -> float:
    """Largest |casadi - sympy| over M and f at random states (relative to max |sympy|)."""
    import sympy as sm

    n = sym["n"]
    args = list(sym["q"]) + list(sym["v"]) + list(sym["T"])
    fM = sm.lambdify(args, sym["M"], "numpy")
    ff = sm.lambdify(args, sym["f"], "numpy")
    rng = np.random.default_rng(seed)
    err = 0.0
    for _ in range(n_points):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, n), rng.uniform(-5, 5, n), rng.uniform(-T_MAX, T_MAX, n)])
        Ms, fs = np.asarray(fM(*x), float), np.asarray(ff(*x), float).ravel()
        Mc, fc = np.array(model.mass(x)), np.array(model.forcing(x)).ravel()
        err = max(err, np.max(np.abs(Mc - Ms)) / np.max(np.abs(Ms)), np.max(np.abs(fc - fs)) / np.max(np.abs(fs)))
    return float(err)


# ---------------------------------------------------------------------------------------------
# the shared problem data
# ---------------------------------------------------------------------------------------------
def trapezoid_weights(N: int) -> np.ndarray:
    w = np.ones(N)
    w[0] = w[-1] = 0.5
    return w


def initial_guess(N: int, n: int = N_LINKS) -> np.ndarray:
    """X (3n, N): angles linear in time from start to end, velocities and torques zero."""
    s = np.linspace(0.0, 1.0, N)
    X = np.zeros((3 * n, N))
    X[:n] = Q_START[:, None] + (Q_END - Q_START)[:, None] * s[None, :]
    return X


def state_bounds(N: int, n: int = N_LINKS):
    """Per-node bounds (3n, N) for our engine: angles and torques bounded, end states fixed."""
    lo = np.tile(np.concatenate([np.full(n, -Q_BOUND), np.full(n, -np.inf), np.full(n, -T_MAX)])[:, None], (1, N))
    hi = -lo
    for k, qv in ((0, Q_START), (N - 1, Q_END)):
        lo[:n, k] = hi[:n, k] = qv
        lo[n:2 * n, k] = hi[n:2 * n, k] = 0.0
    return lo, hi


# ---------------------------------------------------------------------------------------------
# the two engines
# ---------------------------------------------------------------------------------------------
def build_ours(model, N: int, h: float, hessian: str):
    import casadi as ca
    from skiacl.ocp.collocation import Mesh, build_transcription

    n = N_LINKS
    w = ca.DM(trapezoid_weights(N)).T

    def objective(X, U, P, mesh):
        Tn = X[2 * n:3 * n, :]
        J = h * ca.sum2(ca.sum1(Tn ** 2) * w)
        return J, [("torque2", J)]

    opts = dict(IPOPT, **(LBFGS if hessian == "limited-memory" else {}))
    t0 = time.perf_counter()
    tr = build_transcription(model, Mesh.uniform(0.0, h, N - 1), objective, ipopt_options=opts,
                             scale=np.ones(model.nx))
    build = time.perf_counter() - t0
    lo, hi = state_bounds(N)
    lbx, ubx = tr.bounds(lo, hi)
    return dict(tr=tr, lbx=lbx, ubx=ubx, build_seconds=build, options=opts)


def solve_ours(b, X0):
    tr = b["tr"]
    sol = tr.solve(tr.pack(X0, np.zeros((0, tr.mesh.n))), b["lbx"], b["ubx"])
    X, _ = tr.unpack(sol["z"])
    st = sol["stats"]
    return dict(wall=sol["wall"], iterations=int(st["iter_count"]), status=str(st["return_status"]),
                success=bool(st["success"]), f=sol["f"], X=X)


def build_opty(sym, N: int, h: float, tmp_dir: str):
    import opty

    n = N_LINKS
    q, v, T = sym["q"], sym["v"], sym["T"]
    states = list(q) + list(v)
    w = trapezoid_weights(N)
    i0 = 2 * n * N  # torques follow the states in opty's free vector (each trajectory contiguous)

    def obj(free):
        Tn = free[i0:].reshape(n, N)
        return h * float(np.sum(w * np.sum(Tn ** 2, axis=0)))

    def obj_grad(free):
        g = np.zeros_like(free)
        g[i0:] = (2.0 * h * free[i0:].reshape(n, N) * w).ravel()
        return g

    t_end = (N - 1) * h
    inst = [qi.func(0.0) - a for qi, a in zip(q, Q_START)] + [vi.func(0.0) for vi in v]
    inst += [qi.func(t_end) - a for qi, a in zip(q, Q_END)] + [vi.func(t_end) for vi in v]
    bounds = {**{qi: (-Q_BOUND, Q_BOUND) for qi in q}, **{Ti: (-T_MAX, T_MAX) for Ti in T}}
    t0 = time.perf_counter()
    prob = opty.Problem(obj, obj_grad, sym["eom"], states, N, h, instance_constraints=inst,
                        bounds=bounds, integration_method="midpoint", parallel=False,
                        tmp_dir=tmp_dir, backend="cython")
    for k, val in IPOPT.items():
        prob.add_option(k, val)
    prob.add_option("hessian_approximation", "limited-memory")  # cyipopt sets it too (no Hessian)
    build = time.perf_counter() - t0
    assert [str(s) for s in prob.collocator.unknown_input_trajectories] == [str(s) for s in T]
    return dict(prob=prob, build_seconds=build, options=dict(IPOPT, **LBFGS))


def solve_opty(b, X0):
    prob = b["prob"]
    prob.obj_value = []
    t0 = time.perf_counter()
    free, info = prob.solve(X0.ravel())
    wall = time.perf_counter() - t0
    return dict(wall=wall, iterations=max(len(prob.obj_value) - 1, 0), status=info["status_msg"].decode()
                if isinstance(info["status_msg"], bytes) else str(info["status_msg"]),
                success=int(info["status"]) in (0, 1), f=float(info["obj_val"]),
                X=np.asarray(free).reshape(3 * N_LINKS, -1))


def max_residual(model, X: np.ndarray, h: float) -> float:
    """Largest |I| of the midpoint rule at a node trajectory, evaluated by our residual."""
    Xm, Xd = 0.5 * (X[:, :-1] + X[:, 1:]), (X[:, 1:] - X[:, :-1]) / h
    N1 = X.shape[1] - 1
    return float(np.max(np.abs(np.array(model.residual.map(N1)(Xm, Xd, np.zeros((0, N1)))))))


# ---------------------------------------------------------------------------------------------
def portable(path: str) -> str:
    """A path with this environment's prefix replaced by ``<sys.prefix>`` (no machine paths in JSON)."""
    import sys
    prefix = str(Path(sys.prefix).resolve())
    return path.replace(prefix, "<sys.prefix>", 1) if path.startswith(prefix) else path


def loaded_libraries(patterns=("ipopt", "mumps", "blas", "lapack")) -> list[str]:
    """Shared libraries of IPOPT/MUMPS/BLAS mapped into this process (Linux)."""
    out = set()
    try:
        for line in Path("/proc/self/maps").read_text().splitlines():
            p = line.split()[-1]
            if p.startswith("/") and any(s in Path(p).name.lower() for s in patterns):
                out.add(portable(str(Path(p).resolve())))
    except OSError:
        pass
    return sorted(out)


def versions() -> dict:
    import casadi
    import cyipopt
    import sympy

    v = {"python": platform.python_version(), "numpy": np.__version__, "sympy": sympy.__version__,
         "casadi": casadi.__version__, "cyipopt": cyipopt.__version__,
         "cyipopt_ipopt": ".".join(map(str, cyipopt.IPOPT_VERSION)), "cyipopt_file": portable(cyipopt.__file__)}
    for pkg in ("opty", "Cython", "skiacl"):
        try:
            v[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            v[pkg] = None
    return v


def write_casadi_ipopt_pc(dest: str) -> None:
    """Write an ipopt.pc pointing at casadi's bundled IPOPT and print the pip line that rebuilds
    cyipopt against it (so both engines run the same IPOPT library)."""
    import casadi

    cas = Path(casadi.__file__).resolve().parent
    lib = sorted(cas.glob("libipopt.so.*.*.*"))
    ver = lib[-1].name.split(".so.")[-1] if lib else "3.14"
    d = Path(dest)
    d.mkdir(parents=True, exist_ok=True)
    (d / "ipopt.pc").write_text(
        f"prefix={cas}\nlibdir={cas}\nincludedir={cas}/include/coin-or\n\nName: Ipopt\n"
        f"Description: casadi's bundled IPOPT\nVersion: {ver}\nCflags: -I${{includedir}}\n"
        f"Libs: -L${{libdir}} -l:libipopt.so.3\n")
    print(f"PKG_CONFIG_PATH={d} LDFLAGS=-Wl,-rpath,{cas} {sys.executable} -m pip install --no-deps "
          f"--force-reinstall --no-cache-dir --no-binary cyipopt 'cyipopt>=1.5,<2'")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=[50, 200])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "bench" / "archive" / "results" / "peer_opty.json"))
    ap.add_argument("--problem", choices=sorted(PROBLEMS), default="point-to-point")
    ap.add_argument("--no-exact", action="store_true", help="skip our exact-Hessian run")
    ap.add_argument("--write-casadi-ipopt-pc", metavar="DIR",
                    help="write ipopt.pc for casadi's IPOPT into DIR, print the cyipopt rebuild line, exit")
    a = ap.parse_args(argv)
    if a.write_casadi_ipopt_pc:
        write_casadi_ipopt_pc(a.write_casadi_ipopt_pc)
        return 0

    global Q_END, DURATION
    Q_END, DURATION = PROBLEMS[a.problem]

    t0 = time.perf_counter()
    sym = derive()
    model = casadi_model(sym)
    derive_s = time.perf_counter() - t0
    err = check_models(sym, model)
    print(f"EOM: {N_LINKS}-link pendulum derived in {derive_s:.1f} s; casadi vs sympy M, f at 20 random "
          f"states: max rel. difference {err:.1e}", flush=True)
    if err > 1e-12:
        raise SystemExit("casadi and sympy equations of motion differ")

    sizes = []
    for N in a.nodes:
        tmp = tempfile.mkdtemp(prefix=f"peer_opty_{N}_")  # a fresh one per size: opty compiles cold
        h = DURATION / (N - 1)
        X0 = initial_guess(N)
        engines = {"opty (limited-memory)": (build_opty(sym, N, h, tmp), solve_opty),
                   "ours (limited-memory)": (build_ours(model, N, h, "limited-memory"), solve_ours)}
        if not a.no_exact:
            engines["ours (exact Hessian)"] = (build_ours(model, N, h, "exact"), solve_ours)
        runs = {k: [] for k in engines}
        for r in range(a.repeats):  # interleaved rounds
            for k, (b, solve) in engines.items():
                runs[k].append(solve(b, X0))
        res = {}
        for k, (b, _) in engines.items():
            rr = runs[k]
            last = rr[-1]
            res[k] = {"build_seconds": round(b["build_seconds"], 3),
                      "solve_seconds": [round(x["wall"], 4) for x in rr],
                      "median_solve_seconds": round(statistics.median(x["wall"] for x in rr), 4),
                      "iterations": sorted({x["iterations"] for x in rr}),
                      "status": sorted({x["status"] for x in rr}),
                      "success": all(x["success"] for x in rr),
                      "objective": last["f"],
                      "max_dynamics_residual": max_residual(model, last["X"], h),
                      "ms_per_iteration": round(1e3 * statistics.median(x["wall"] / max(x["iterations"], 1)
                                                                       for x in rr), 3)}
        Xo, Xl = runs["opty (limited-memory)"][-1]["X"], runs["ours (limited-memory)"][-1]["X"]
        fo, fl = res["opty (limited-memory)"]["objective"], res["ours (limited-memory)"]["objective"]
        cmp = {"objective_rel_diff_opty_vs_ours": abs(fo - fl) / abs(fl),
               "max_abs_diff_trajectories_opty_vs_ours": float(np.max(np.abs(Xo - Xl))),
               "ratio_opty_over_ours_limited_memory": round(res["opty (limited-memory)"]["median_solve_seconds"]
                                                            / res["ours (limited-memory)"]["median_solve_seconds"], 3)}
        if not a.no_exact:
            fe = res["ours (exact Hessian)"]["objective"]
            cmp["objective_rel_diff_ours_exact_vs_opty"] = abs(fe - fo) / abs(fo)
            cmp["same_optimum_all"] = bool(max(abs(fe - fo), abs(fl - fo)) <= 1e-6 * abs(fo))
            cmp["ratio_opty_over_ours_exact"] = round(res["opty (limited-memory)"]["median_solve_seconds"]
                                                      / res["ours (exact Hessian)"]["median_solve_seconds"], 3)
        tr = engines["ours (limited-memory)"][0]["tr"]
        prob = engines["opty (limited-memory)"][0]["prob"]
        sizes.append({"nodes": N, "step": h, "variables": {"opty": int(prob.num_free), "ours": tr.n_var},
                      "constraints": {"opty": int(prob.num_constraints), "ours": tr.n_con},
                      "engines": res, "comparison": cmp})
        print(f"\nN = {N} nodes (h = {h * 1e3:.2f} ms), {a.repeats} interleaved repeats:")
        for k, v in res.items():
            print(f"  {k:24s} build {v['build_seconds']:7.2f} s  solve median {v['median_solve_seconds']:8.4f} s  "
                  f"iters {v['iterations']}  {v['ms_per_iteration']:.2f} ms/iter  J = {v['objective']:.8g}  "
                  f"{'/'.join(v['status'])}  max|I| {v['max_dynamics_residual']:.1e}")
        print("  " + "  ".join(f"{k} = {v:.3g}" for k, v in cmp.items()), flush=True)

    libs = loaded_libraries()
    import cyipopt
    key = f"{a.problem}, opty on IPOPT {'.'.join(map(str, cyipopt.IPOPT_VERSION))}"
    record = {"problem": a.problem, "q_end": Q_END.tolist(), "duration_s": DURATION, "repeats": a.repeats,
              "versions": versions(), "libraries_loaded": libs,
              "ipopt_note": ("both engines load the same libipopt file" if len([p for p in libs if "libipopt" in p]) == 1
                             else "the engines load different IPOPT builds (see libraries_loaded)"),
              "casadi_vs_sympy_eom_max_rel_diff": err, "derive_seconds": round(derive_s, 3), "sizes": sizes,
              "when": time.strftime("%Y-%m-%d %H:%M:%S")}
    out = Path(a.out)
    doc = json.loads(out.read_text()) if out.exists() else {}
    doc.update({"benchmark": "peer_opty",
                "problem": {"system": f"planar {N_LINKS}-link pendulum, uniform rods, torque at every joint",
                            "mass_kg": MASS, "length_m": LENGTH, "torque_bound": T_MAX, "angle_bound": Q_BOUND,
                            "q_start": Q_START.tolist(),
                            "variants": {k: {"q_end": v[0].tolist(), "duration_s": v[1]} for k, v in PROBLEMS.items()},
                            "objective": "h * sum_i w_i |T_i|^2, trapezoid weights, torques on the nodes",
                            "transcription": "midpoint rule, torques averaged over each interval (opty midpoint)",
                            "boundary_conditions": "opty: instance_constraints; ours: fixed bounds",
                            "initial_guess": "angles linear in time, velocities and torques zero"},
                "ipopt_options": dict(IPOPT, **LBFGS),
                "machine": {"cpu_count": os.cpu_count(), "threads": os.environ["OMP_NUM_THREADS"],
                            "shared": "yes: other benchmarks ran on the 2 cores at the same time; the "
                                      "engines were interleaved round by round so the load hits both"}})
    doc.setdefault("runs", {})[key] = record
    from benchio import save_json
    save_json(doc, out)  # atomic, no machine paths
    print(f"\nwrote {out} (runs[{key!r}]); libraries: {', '.join(Path(p).name for p in libs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
