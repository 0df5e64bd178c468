"""Ask IPOPT, cheaply and before any job, whether configured options exist and are valid.

Two questions, each answered in milliseconds without solving anything:

* **Does an option exist, and is its value valid?** CasADi's IPOPT interface looks every option
  up in IPOPT's registered options when a solver is created ("No such IPOPT option", or IPOPT's
  own "Setting: ... is not a valid setting for Option: ..." with the valid range). A solver for
  a one-variable problem is created with the option alone; nothing is solved.
* **Is a linear solver available?** IPOPT (3.14 and later) reports its linear solvers as bit
  flags through ``IpoptGetAvailableLinearSolvers(buildinonly)`` (coin-or/Ipopt,
  ``src/Algorithm/LinearSolvers/IpLinearSolvers.h``): with ``buildinonly=1`` those linked into
  the library, with 0 also those it would load from a shared library at run time (the HSL
  solvers from ``libhsl.so``, option ``hsllib``; Pardiso from ``libpardiso.so``, option
  ``pardisolib``). A run-time solver counts as available only if that library loads. CasADi's
  wheels link MUMPS and SPRAL; the HSL solvers (ma27, ma57, ma77, ma86, ma97) need a separately
  obtained ``libhsl.so``. Asking IPOPT to *solve* with an unavailable HSL solver is not safe as a
  probe (with ma97 it can crash the process), so only the flags and the library are checked.
"""
from __future__ import annotations

import contextlib
import ctypes
import glob
import io
import os
import sys
import tempfile
from functools import lru_cache
from typing import Any, Iterator, Mapping

__all__ = ["LINEAR_SOLVER_FLAGS", "available_linear_solvers", "option_problem", "option_set_problems"]

#: IPOPTLINEARSOLVER_* bit flags of IpLinearSolvers.h.
LINEAR_SOLVER_FLAGS = {"ma27": 0x001, "ma57": 0x002, "ma77": 0x004, "ma86": 0x008, "ma97": 0x010,
                       "pardiso": 0x040, "pardisomkl": 0x080, "spral": 0x100, "wsmp": 0x200,
                       "mumps": 0x400}
_HSL = ("ma27", "ma57", "ma77", "ma86", "ma97")
_DEFAULT_LIBS = {"hsllib": ("libhsl.so", "libcoinhsl.so"), "pardisolib": ("libpardiso.so",)}


def _ipopt_library() -> ctypes.CDLL | None:
    import casadi
    for path in sorted(glob.glob(os.path.join(os.path.dirname(casadi.__file__), "libipopt.so*"))):
        try:
            return ctypes.CDLL(path)
        except OSError:
            continue
    return None


def _loads(names) -> bool:
    for name in names:
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


@lru_cache(maxsize=None)
def available_linear_solvers(hsllib: str | None = None, pardisolib: str | None = None) -> frozenset[str]:
    """Names of the linear solvers this IPOPT can use (see the module docstring)."""
    lib = _ipopt_library()
    if lib is None or not hasattr(lib, "IpoptGetAvailableLinearSolvers"):
        return frozenset({"mumps"})        # what CasADi's IPOPT always has
    fn = lib.IpoptGetAvailableLinearSolvers
    fn.restype, fn.argtypes = ctypes.c_uint, [ctypes.c_int]
    built_in, loadable = int(fn(1)), int(fn(0))
    out = {n for n, bit in LINEAR_SOLVER_FLAGS.items() if built_in & bit}
    runtime = {n for n, bit in LINEAR_SOLVER_FLAGS.items() if loadable & bit and not built_in & bit}
    if runtime & set(_HSL) and _loads((hsllib,) if hsllib else _DEFAULT_LIBS["hsllib"]):
        out |= runtime & set(_HSL)
    if runtime & {"pardiso"} and _loads((pardisolib,) if pardisolib else _DEFAULT_LIBS["pardisolib"]):
        out.add("pardiso")
    return frozenset(out)


def _flush_c_stdio() -> None:
    """fflush(NULL): write out C's stdio buffers (before file descriptor 1 is switched back)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no C library symbols in this process
        pass


@contextlib.contextmanager
def _captured_stdout() -> Iterator[list]:
    """Capture what IPOPT prints about a refused option: CasADi routes IPOPT's journal through
    Python's ``sys.stdout``, IPOPT itself may print on file descriptor 1; both are caught. Yields
    a list that holds the text afterwards."""
    out: list = []
    sys.stdout.flush()
    _flush_c_stdio()
    saved_fd, saved_py = os.dup(1), sys.stdout
    buf = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        sys.stdout = buf
        try:
            yield out
        finally:
            sys.stdout = saved_py
            _flush_c_stdio()      # C's buffered stdout, before descriptor 1 is switched back
            os.dup2(saved_fd, 1)
            os.close(saved_fd)
            tmp.seek(0)
            out.append(buf.getvalue() + tmp.read().decode("utf-8", "replace"))


def _expected_text(text: str) -> str:
    """What IPOPT's option documentation (printed on a refused value) says is valid: the range
    line of a number ("0 <= (5) <= 12", default in parentheses) or the valid settings."""
    lines = text.splitlines()
    if "Valid Settings:" in text:
        i = next(k for k, ln in enumerate(lines) if ln.strip() == "Valid Settings:")
        names = []
        for ln in lines[i + 1:]:
            if not ln.startswith(("\t", " ")) or not ln.strip():
                break
            names.append(ln.split()[0])
        return "one of " + ", ".join(names) if names else ""
    rng = [ln.strip() for ln in lines if "<" in ln and "(" in ln]
    return f"{rng[0]} (IPOPT's range, default in parentheses)" if rng else ""


@lru_cache(maxsize=None)
def _probe(key: str, value_repr: str, value: Any) -> str | None:
    import casadi as ca
    x = ca.SX.sym("x")
    opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, f"ipopt.{key}": value}
    with _captured_stdout() as text:
        try:
            ca.nlpsol("skiacl_option_probe", "ipopt", {"x": x, "f": x ** 2}, opts)
            err = None
        except RuntimeError as exc:
            err = str(exc).strip().splitlines()[-1]
    said = _expected_text("".join(text))
    if err is None:
        return None
    if "No such IPOPT option" in err:
        return "IPOPT has no such option"
    if "type mismatch" in err.lower():
        return f"IPOPT refused the value {value_repr} (wrong type for this option)"
    return f"IPOPT refused the value {value_repr}" + (f"; expected {said}" if said else f" ({err})")


def option_problem(key: str, value: Any, options: Mapping[str, Any] | None = None) -> str | None:
    """Why IPOPT would refuse option ``key`` = ``value`` (None if it accepts it). ``options`` is the
    whole set (for ``hsllib``/``pardisolib`` when checking ``linear_solver``)."""
    if isinstance(value, (dict, list, tuple)) or value is None:
        return f"expected a number or a string, got {type(value).__name__}"
    problem = _probe(str(key), repr(value), value)
    if problem is None and key == "linear_solver":
        opts = dict(options or {})
        avail = available_linear_solvers(opts.get("hsllib"), opts.get("pardisolib"))
        name = str(value).lower()
        if name not in avail:
            extra = (" (the HSL solvers need libhsl.so on the library path, or the option hsllib)"
                     if name in _HSL else "")
            return (f"linear solver {value!r} is not available in this IPOPT{extra}; available: "
                    f"{', '.join(sorted(avail))}")
    return problem


def option_set_problems(options: Mapping[str, Any]) -> dict[str, str]:
    """``{key: problem}`` for every option of ``options`` that IPOPT would refuse."""
    out = {}
    for key, value in options.items():
        p = option_problem(key, value, options)
        if p:
            out[key] = p
    return out
