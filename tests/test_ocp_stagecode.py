"""Compiled interval derivatives (skiacl.ocp.stagecode) against CasADi's own and against finite
differences; the library cache; a solve that must not depend on how derivatives are evaluated."""
from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from helpers import model_with
from skiacl.ocp.collocation import Mesh, build_transcription, default_bounds, state_scale
from skiacl.ocp.stagecode import compile_cached


def _objective(model):
    ia = 2 * model.nq + model.nmus

    def objective(X, U, P, mesh):
        Xm = 0.5 * (X[:, :-1] + X[:, 1:])
        j = ca.sum2(ca.sum1(Xm[ia:, :] ** 2) * ca.DM(mesh.weights).T) + 0.1 * ca.sumsqr(U)
        return j, [("j", j)]
    return objective


def _point(model, mesh, rng):
    lo, hi = default_bounds(model)
    lo, hi = np.nan_to_num(lo, neginf=-1.0), np.nan_to_num(hi, posinf=1.0)
    X = lo[:, None] + (hi - lo)[:, None] * rng.uniform(0.3, 0.7, size=(model.nx, mesh.n + 1))
    X[0] = 5.0 + rng.normal(size=mesh.n + 1)
    X[1] = 1.0
    X[model.nq:2 * model.nq] = rng.normal(size=(model.nq, mesh.n + 1))
    return X, rng.uniform(size=(model.nu, mesh.n))


@pytest.fixture(scope="module")
def pair():
    """The skier's OP on a graded mesh (unequal steps) with CasADi's and compiled derivatives."""
    m = model_with(None)
    mesh = Mesh(0.0, np.array([0.01, 0.005, 0.005, 0.02]))
    sx = build_transcription(m, mesh, _objective(m), ipopt_options={"print_level": 0})
    cc = build_transcription(m, mesh, _objective(m), ipopt_options={"print_level": 0}, derivatives="compiled",
                             log=lambda msg: None)
    return m, mesh, sx, cc


def test_compiled_jacobian_and_hessian_equal_casadi_sx(pair):
    m, mesh, sx, cc = pair
    rng = np.random.default_rng(3)
    z = sx.pack(*_point(m, mesh, rng))
    lam = rng.normal(size=sx.n_con)
    g1, J1 = sx.solver.get_function("nlp_jac_g")(z, [])
    g2, J2 = cc.solver.get_function("nlp_jac_g")(z, [])
    np.testing.assert_allclose(np.array(g2).ravel(), np.array(g1).ravel(), rtol=1e-12, atol=1e-12)
    J1, J2 = np.array(ca.densify(J1)), np.array(ca.densify(J2))
    assert np.abs(J1).max() > 1.0
    np.testing.assert_allclose(J2, J1, rtol=1e-11, atol=1e-11 * np.abs(J1).max())
    H1 = np.array(ca.densify(sx.solver.get_function("nlp_hess_l")(z, [], 0.7, lam)))
    H2 = np.array(ca.densify(cc.solver.get_function("nlp_hess_l")(z, [], 0.7, lam)))
    assert np.abs(H1).max() > 1.0
    np.testing.assert_allclose(H2, H1, rtol=1e-10, atol=1e-11 * np.abs(H1).max())
    assert np.all(np.tril(H2, -1) == 0.0)  # IPOPT gets the upper triangle only


def test_compiled_jacobian_matches_central_differences(pair):
    m, mesh, _, cc = pair
    rng = np.random.default_rng(4)
    z = cc.pack(*_point(m, mesh, rng))
    d = rng.normal(size=z.size)
    jac = cc.solver.get_function("nlp_jac_g")
    g = lambda v: np.array(jac(v, [])[0]).ravel()  # noqa: E731
    e = 1e-6
    fd = (g(z + e * d) - g(z - e * d)) / (2 * e)
    Jd = np.array(ca.mtimes(jac(z, [])[1], ca.DM(d))).ravel()
    np.testing.assert_allclose(Jd, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_hessian_blocks_of_neighbouring_intervals_are_summed(pair):
    """Multipliers on one interval only: the Hessian is that interval's block; on two neighbours,
    the shared node's entries are the sum of both."""
    m, mesh, sx, cc = pair
    rng = np.random.default_rng(5)
    z = sx.pack(*_point(m, mesh, rng))
    hess = cc.solver.get_function("nlp_hess_l")
    lam = np.zeros(sx.n_con)
    parts = []
    for k in (1, 2):
        lk = lam.copy()
        lk[k * m.nx:(k + 1) * m.nx] = rng.normal(size=m.nx)
        parts.append(lk)
    H = [np.array(ca.densify(hess(z, [], 0.0, lk))) for lk in parts]
    Hsum = np.array(ca.densify(hess(z, [], 0.0, parts[0] + parts[1])))
    node2 = slice(2 * m.nx, 3 * m.nx)  # shared by intervals 1 and 2
    assert np.abs(H[0][node2, node2]).max() > 0 and np.abs(H[1][node2, node2]).max() > 0
    np.testing.assert_allclose(Hsum, H[0] + H[1], rtol=1e-12, atol=1e-12 * np.abs(Hsum).max())


def test_library_cache_reuses_and_separates(tmp_path):
    x = ca.SX.sym("x", 2)
    f = ca.Function("skiacl_test_sq", [x], [x ** 2])
    logs = []
    a = compile_cached([f], tmp_path, log=logs.append)
    mtime = a.stat().st_mtime_ns
    b = compile_cached([f], tmp_path, log=logs.append)
    assert a == b and b.stat().st_mtime_ns == mtime and len(logs) == 1  # second call: no compile
    c = compile_cached([f], tmp_path, flags=("-O0",), log=logs.append)
    assert c != a and len(logs) == 2
    ext = ca.external("skiacl_test_sq", str(a))
    np.testing.assert_allclose(np.array(ext([3.0, -2.0])).ravel(), [9.0, 4.0])
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]  # no temporary file left


def test_failing_compiler_is_reported(tmp_path):
    x = ca.SX.sym("x")
    f = ca.Function("skiacl_test_id", [x], [2 * x])
    with pytest.raises(RuntimeError, match="not usable"):
        compile_cached([f], tmp_path, cc="no-such-compiler-skiacl")
    with pytest.raises(RuntimeError, match="failed on"):
        compile_cached([f], tmp_path, flags=("-fno-such-flag-skiacl",), log=lambda m: None)
    assert not list(tmp_path.glob("*.so"))


@pytest.mark.numerics
def test_solution_does_not_depend_on_derivative_evaluation(tmp_path):
    """A damped pendulum swing-up (duck-typed implicit model) solved with both derivative modes:
    same optimum, same iterations.

    Why the bounds hold on any machine: the two modes evaluate the same derivatives to rounding
    (tested above), this small smooth problem has one optimum in the basin of the guess, and both
    solves stop at IPOPT's KKT error 1e-10; so J agrees to 1e-8 relative and z to 1e-6 whatever
    the arithmetic, and the two Newton paths differ by rounding only, which moves the stopping
    test by at most one iteration (the alternate floating-point run of .ci/run checks it)."""
    g, l, c = 9.81, 1.0, 0.3
    x, xd, u = ca.SX.sym("x", 2), ca.SX.sym("xd", 2), ca.SX.sym("u", 1)
    res = ca.Function("residual", [x, xd, u], [ca.vertcat(xd[0] - x[1], xd[1] + g / l * ca.sin(x[0]) + c * x[1] - 30 * (u - 0.5))])
    model = SimpleNamespace(nx=2, nu=1, residual=res)
    mesh = Mesh.uniform(0.0, 0.05, 40)

    def objective(X, U, P, mesh_):
        j = ca.sumsqr(U - 0.5) * mesh_.steps[0]
        return j, [("effort", j)]
    out = []
    for mode in ("sx", "compiled"):
        tr = build_transcription(model, mesh, objective, ipopt_options={"print_level": 0, "tol": 1e-10},
                                 scale=np.ones(2), derivatives=mode, codegen={"cache_dir": str(tmp_path)},
                                 log=lambda m: None)
        xl = np.full((2, mesh.n + 1), -np.inf)
        xh = np.full((2, mesh.n + 1), np.inf)
        xl[:, 0] = xh[:, 0] = [0.0, 0.0]
        xl[:, -1] = xh[:, -1] = [np.pi, 0.0]
        lbx, ubx = tr.bounds(xl, xh)
        X0 = np.vstack([np.linspace(0, np.pi, mesh.n + 1), np.full(mesh.n + 1, np.pi / 2)])
        sol = tr.solve(np.clip(tr.pack(X0, np.full((1, mesh.n), 0.5)), lbx, ubx), lbx, ubx)
        assert sol["stats"]["return_status"] == "Solve_Succeeded"
        out.append(sol)
    assert out[0]["f"] > 1e-3
    assert out[1]["f"] == pytest.approx(out[0]["f"], rel=1e-8)
    np.testing.assert_allclose(out[1]["z"], out[0]["z"], atol=1e-6)
    assert abs(out[1]["stats"]["iter_count"] - out[0]["stats"]["iter_count"]) <= 1


def _compile_in_child(args):
    cache, q = args
    x = ca.SX.sym("x", 3)
    f = ca.Function("skiacl_test_race", [x], [ca.sin(x) * x])
    logs = []
    path = compile_cached([f], cache, log=logs.append)
    q.put((str(path), len(logs)))


def test_concurrent_processes_compile_once(tmp_path):
    """Two processes asking for the same library at once: one compiles, the other waits on the lock
    and loads the finished file; no temporary file is left."""
    import multiprocessing as mp
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    procs = [ctx.Process(target=_compile_in_child, args=((tmp_path, q),)) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    results = [q.get(timeout=5) for _ in procs]
    assert all(p.exitcode == 0 for p in procs)
    assert results[0][0] == results[1][0]
    assert sorted(n for _, n in results) == [0, 1]
    ext = ca.external("skiacl_test_race", results[0][0])
    np.testing.assert_allclose(np.array(ext([1.0, 2.0, 3.0])).ravel(), np.sin([1, 2, 3]) * [1, 2, 3])
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]  # no temporary file left


def test_equal_pairs_rows_in_both_derivative_modes():
    """Linear equality rows X[r, 0] = X[r, 1] (OP_ref's muscle steady start): the constraint values
    are the differences in model units, and CasADi's and the compiled Jacobians and Hessians agree
    with them appended (the Hessian gets nothing from linear rows)."""
    m = model_with(None)
    mesh = Mesh(0.0, np.array([0.01, 0.02]))
    rows = list(range(2 * m.nq, m.nx))
    pairs = [((r, 0), (r, 1)) for r in rows]
    sx = build_transcription(m, mesh, _objective(m), ipopt_options={"print_level": 0}, equal_pairs=pairs)
    cc = build_transcription(m, mesh, _objective(m), ipopt_options={"print_level": 0}, derivatives="compiled",
                             log=lambda msg: None, equal_pairs=pairs)
    assert sx.n_con == cc.n_con == m.nx * mesh.n + len(rows)
    rng = np.random.default_rng(7)
    X, U = _point(m, mesh, rng)
    z = sx.pack(X, U)
    g1, J1 = sx.solver.get_function("nlp_jac_g")(z, [])
    g2, J2 = cc.solver.get_function("nlp_jac_g")(z, [])
    g1, g2 = np.array(g1).ravel(), np.array(g2).ravel()
    np.testing.assert_allclose(g2, g1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g1[m.nx * mesh.n:], (X[rows, 0] - X[rows, 1]) / state_scale(m)[rows], rtol=1e-12)
    np.testing.assert_allclose(np.array(ca.densify(J2)), np.array(ca.densify(J1)), rtol=1e-11, atol=1e-9)
    lam = rng.normal(size=sx.n_con)
    H1 = np.array(ca.densify(sx.solver.get_function("nlp_hess_l")(z, [], 0.7, lam)))
    H2 = np.array(ca.densify(cc.solver.get_function("nlp_hess_l")(z, [], 0.7, lam)))
    np.testing.assert_allclose(H2, H1, rtol=1e-10, atol=1e-10 * np.abs(H1).max())
