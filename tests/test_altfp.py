"""The second floating-point environment of .ci/altfp is really in force when the `numerics` tests
are rerun in it: IPOPT's and MUMPS's BLAS is the shim's, and libm takes its non-FMA code path.
Skipped outside that environment (SKIACL_ALTFP unset)."""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys

import numpy as np
import pytest

ALTFP = os.environ.get("SKIACL_ALTFP", "")
pytestmark = [pytest.mark.numerics,
              pytest.mark.skipif(not ALTFP, reason="not in .ci/altfp's environment (SKIACL_ALTFP unset)")]

EXP_BITS = ("import ctypes, hashlib, numpy as np; f = ctypes.CDLL('libm.so.6').exp; "
            "f.restype = ctypes.c_double; f.argtypes = [ctypes.c_double]; "
            "x = np.random.default_rng(0).uniform(-10, 10, 20000); "
            "print(hashlib.sha256(np.array([f(v) for v in x]).tobytes()).hexdigest())")


def _ipopt_loaded() -> None:
    import casadi as ca
    x = ca.SX.sym("x", 3)
    s = ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(x - 1)}, {"ipopt.print_level": 0, "print_time": 0})
    s(x0=np.zeros(3))


def test_ipopt_and_mumps_use_the_shims_blas():
    settings = dict(kv.split("=") for kv in ALTFP.split(","))
    _ipopt_loaded()
    blas = ctypes.CDLL("libcasadi-tp-openblas.so.0")  # by soname: the object IPOPT's plugins bound to
    if settings["blas"] == "bundled":
        assert not hasattr(blas, "skiacl_altblas_shim")
        return
    assert hasattr(blas, "skiacl_altblas_shim"), "casadi's own BLAS is loaded, not .ci/altfp's shim"
    maps = open("/proc/self/maps").read()
    lib = {"openblas": "openblas-serial/libopenblas", "reference": "/blas/libblas.so"}[settings["blas"]]
    assert lib in maps, f"{lib} is not mapped"


def test_libm_takes_another_code_path():
    settings = dict(kv.split("=") for kv in ALTFP.split(","))
    if settings["libm"] != "nofma":
        pytest.skip("libm unchanged")
    here = subprocess.run([sys.executable, "-c", EXP_BITS], capture_output=True, text=True, check=True).stdout
    env = {k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES"}
    plain = subprocess.run([sys.executable, "-c", EXP_BITS], capture_output=True, text=True, check=True,
                           env=env).stdout
    cpu = open("/proc/cpuinfo").read()
    if " fma " not in cpu:
        pytest.skip("this CPU has no FMA: libm's default path is the non-FMA one already")
    assert here != plain, "exp() rounds the same with and without glibc.cpu.hwcaps=-AVX2,-FMA"
