"""Compiled per-interval derivatives of the collocation constraints, mapped over the mesh.

IPOPT spends a third of an OP_per iteration evaluating the constraint Jacobian and the
Lagrangian Hessian when CasADi's SX virtual machine walks the expanded graph of the whole NLP.
Every interval's constraint is the same function of (z_k, z_{k+1}, u_k, h_k), so this module

1. builds, for one interval, the residual, its Jacobian (nx x (2 nx + nu)) and the upper
   triangle of the Hessian of lam' r (the constraints' part of the Lagrangian Hessian);
2. generates C code for those two functions and compiles it once with gcc into a shared library
   cached by the SHA-256 of the code and the compiler command (so OP_ref, OP_per and every mesh of
   the same model share one library, and a second process finds it ready);
3. maps the compiled functions over the N intervals and scatters their non-zeros into the NLP's
   sparse Jacobian and Hessian with constant 0/1 matrices (Hessian blocks of neighbouring
   intervals overlap on the shared node and are summed).

The result is exactly the NLP of :func:`skiacl.ocp.collocation.build_transcription`: same
variables, constraints and derivatives (bitwise equal blocks in the tests), handed to IPOPT
through CasADi's ``jac_g`` and ``hess_lag`` options.
"""
from __future__ import annotations

import fcntl
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..fileio import atomic_path


def default_cache_dir() -> Path:
    """``$SKIACL_CACHE`` or ``$XDG_CACHE_HOME/skiacl`` (default ``~/.cache/skiacl``)."""
    if os.environ.get("SKIACL_CACHE"):
        return Path(os.environ["SKIACL_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "skiacl"


def interval_functions(residual: ca.Function, nx: int, nu: int, scale: np.ndarray) -> tuple[ca.Function, ca.Function]:
    """One interval's constraint derivatives in scaled variables (x = scale * z).

    ``stage_jac(za, zb, u, h) -> (r, dr/d[za; zb; u])`` and
    ``stage_hess(za, zb, u, h, lam) -> triu(d2(lam' r)/d[za; zb; u]^2)``, where r is the implicit
    residual at the midpoint, ``residual((xa + xb)/2, (xb - xa)/h, u)``, h in seconds.
    """
    s = ca.DM(np.asarray(scale, float))
    za, zb = ca.SX.sym("za", nx), ca.SX.sym("zb", nx)
    u, h, lam = ca.SX.sym("u", nu), ca.SX.sym("h"), ca.SX.sym("lam", nx)
    xa, xb = za * s, zb * s
    r = residual(0.5 * (xa + xb), (xb - xa) / h, u)
    w = ca.vertcat(za, zb, u)
    jac = ca.Function("skiacl_stage_jac", [za, zb, u, h], [r, ca.jacobian(r, w)])
    hess = ca.Function("skiacl_stage_hess", [za, zb, u, h, lam], [ca.triu(ca.hessian(ca.dot(lam, r), w)[0])])
    return jac, hess


@functools.lru_cache(maxsize=None)
def _compiler_id(cc: str) -> str:
    """The compiler's version line (part of the cache key), asked once per process."""
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError, IndexError) as exc:
        raise RuntimeError(f"C compiler {cc!r} (ocp.codegen.compiler) not usable: {exc}; install it or set "
                           f"ocp.derivatives: sx to run without compiled derivatives") from exc


def compile_cached(functions: list[ca.Function], cache_dir: str | Path | None = None, cc: str = "gcc",
                   flags: tuple[str, ...] = ("-O1",), log=print) -> Path:
    """Shared library with C code for ``functions``, compiled once and cached by content hash.

    The file name is the SHA-256 of the generated source, the compiler's version line and the
    flags; a library already in the cache is reused. Concurrent processes serialise on a lock file
    and the library is written under a temporary name and renamed, so no process ever loads a
    partly written file. Raises RuntimeError when the compiler fails (message has its stderr).
    """
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="skiacl_cg_") as tmp:
        gen = ca.CodeGenerator("stagecode.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        gen.generate(tmp + os.sep)
        src = Path(tmp) / "stagecode.c"
        key = hashlib.sha256(src.read_bytes() + _compiler_id(cc).encode() + " ".join(flags).encode()).hexdigest()[:20]
        lib = cache / f"stagecode_{key}.so"
        if lib.exists():
            return lib
        with open(cache / f"stagecode_{key}.lock", "w") as lock:  # closing it releases the lock
            try:
                fcntl.flock(lock, fcntl.LOCK_EX)
            except OSError:  # file systems without locks: compile anyway, the rename stays atomic
                pass
            if lib.exists():  # another process compiled it while we waited
                return lib
            with atomic_path(cache / f"stagecode_{key}.c") as c_copy:  # kept beside the library
                shutil.copy(src, c_copy)
            log(f"compiling interval derivatives ({src.stat().st_size / 1e6:.1f} MB of C, {cc} "
                f"{' '.join(flags)}) into {lib}")
            with atomic_path(lib) as part:  # the compiler writes a temporary file, renamed when done
                res = subprocess.run([cc, *flags, "-fPIC", "-shared", "-o", str(part), str(src), "-lm"],
                                     capture_output=True, text=True)
                if res.returncode != 0:
                    raise RuntimeError(f"{cc} failed on {cache / f'stagecode_{key}.c'}: {res.stderr[-2000:]}")
    return lib


def _scatter(nrow: int, ncol: int, rows: np.ndarray, cols: np.ndarray) -> tuple[ca.Sparsity, ca.DM]:
    """Sparsity of the (row, col) entries and the 0/1 matrix summing entry values into its
    non-zeros (column-major order); duplicate entries are added."""
    key = cols.astype(np.int64) * nrow + rows.astype(np.int64)
    uniq, inv = np.unique(key, return_inverse=True)
    sp = ca.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    a = ca.DM(ca.Sparsity.triplet(len(uniq), len(key), inv.tolist(), list(range(len(key)))), 1.0)
    return sp, a


@dataclass
class StageDerivatives:
    """The NLP's ``jac_g`` and ``hess_lag`` built from compiled interval functions."""

    jac_g: ca.Function
    hess_lag: ca.Function
    library: Path


def nlp_derivatives(residual: ca.Function, nx: int, nu: int, scale: np.ndarray, steps: np.ndarray,
                    objective_hessian: ca.Function, n_param: int, cache_dir=None, compiler: str = "gcc",
                    flags=("-O1",), log=print, linear_rows: ca.DM | None = None) -> StageDerivatives:
    """Jacobian of the constraints and upper-triangular Lagrangian Hessian of the collocation NLP
    with decision vector z = [vec(Zx); vec(U)] (Zx: nx x (N+1) scaled states, U: nu x N) and
    constraints g = vec(R), R[:, k] the residual of interval k (``steps[k]`` seconds).

    ``objective_hessian(z, p) -> triu(d2 f/dz2)`` is the objective's part (cheap SX);
    ``cache_dir``, ``compiler`` and ``flags`` are the config's ``ocp.codegen`` keys.
    Signatures follow CasADi's nlpsol: ``jac_g(x, p) -> (g, jac_g_x)``,
    ``hess_lag(x, p, lam_f, lam_g) -> triu_hess_gamma_x_x``. ``linear_rows``: optional constant
    matrix A of extra constraints A z appended after the dynamics (no Hessian contribution).
    """
    steps = np.asarray(steps, float)
    n = len(steps)
    jac1, hess1 = interval_functions(residual, nx, nu, scale)
    lib = compile_cached([jac1, hess1], cache_dir, compiler, tuple(flags), log)
    jac_c = ca.external(jac1.name(), str(lib))
    hess_c = ca.external(hess1.name(), str(lib))
    nxz, nz = nx * (n + 1), nx * (n + 1) + nu * n
    ng = nx * n
    # global column of each local variable [za; zb; u] of interval k
    local = np.arange(nx)
    cols_k = [np.concatenate([k * nx + local, (k + 1) * nx + local, nxz + k * nu + np.arange(nu)]) for k in range(n)]
    # Jacobian entries, in the order of the mapped output's non-zeros (interval by interval)
    jsp = jac1.sparsity_out(1)
    jr, jc = np.array(jsp.get_triplet()[0]), np.array(jsp.get_triplet()[1])
    J_sp, J_a = _scatter(ng, nz, np.concatenate([k * nx + jr for k in range(n)]),
                         np.concatenate([cols_k[k][jc] for k in range(n)]))
    hsp = hess1.sparsity_out(0)
    hr, hc = np.array(hsp.get_triplet()[0]), np.array(hsp.get_triplet()[1])
    H_sp, H_a = _scatter(nz, nz, np.concatenate([cols_k[k][hr] for k in range(n)]),
                         np.concatenate([cols_k[k][hc] for k in range(n)]))
    x = ca.MX.sym("x", nz)
    p = ca.MX.sym("p", n_param)
    Zx = ca.reshape(x[:nxz], nx, n + 1)
    U = ca.reshape(x[nxz:], nu, n)
    hrow = ca.DM(steps).T
    r, jb = jac_c.map(n)(Zx[:, :-1], Zx[:, 1:], U, hrow)
    J = ca.MX(J_sp, ca.mtimes(J_a, jb.nz[:]))
    gv = ca.vec(r)
    ne = 0
    if linear_rows is not None:
        ne = int(linear_rows.size1())
        gv = ca.vertcat(gv, ca.mtimes(ca.MX(linear_rows), x))
        J = ca.vertcat(J, ca.MX(linear_rows))
    jac_g = ca.Function("nlp_jac_g", [x, p], [gv, J], ["x", "p"], ["g", "jac_g_x"])
    lam_f = ca.MX.sym("lam_f")
    lam_g_all = ca.MX.sym("lam_g", ng + ne)
    lam_g = lam_g_all[:ng]
    hb = hess_c.map(n)(Zx[:, :-1], Zx[:, 1:], U, hrow, ca.reshape(lam_g, nx, n))
    H = ca.MX(H_sp, ca.mtimes(H_a, hb.nz[:])) + lam_f * objective_hessian(x, p)
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g_all], [H], ["x", "p", "lam_f", "lam_g"],
                           ["triu_hess_gamma_x_x"])
    return StageDerivatives(jac_g, hess_lag, lib)
