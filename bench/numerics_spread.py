"""The spread of every solver-dependent test quantity across floating-point environments.

A tolerance on the result of a nonconvex IPOPT solve holds on any machine only if it covers what
another CPU computes. Two things differ between x86-64 machines and change IPOPT's path: the BLAS
kernels under IPOPT and MUMPS, and libm's code path for the transcendental functions (glibc
chooses FMA versions where the CPU has FMA). ``.ci/altfp`` switches both on one machine. This
benchmark runs the tests marked ``numerics`` in each environment below, collects the quantities
they assert on (tests/conftest.py ``numerics`` fixture, $SKIACL_NUMERICS_RECORD) and, per
quantity, gives its value in each environment, its spread, the test's bound and the margin (how
far the worst environment is from the bound). It also runs a probe of the coarse test problem
(``--probe``): OP_ref's J, OP_per(0)'s J2 and the continuation against the direct solve at the
study's perturbation size, to show which numbers are not machine-free.

    python bench/numerics_spread.py [--envs default,libm_nofma,blas_openblas,blas_reference,ci_alt]
                                    [--tests tests/test_ocp_continuation.py ...]
                                    [--out bench/results/numerics_spread.json]

One thread per process. Needs gcc and, for the BLAS environments, Debian's libopenblas0-serial and
libblas3 (``.ci/altfp`` installs them as root).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import xml.etree.ElementTree as ET  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, save_json  # noqa: E402

#: name -> (.ci/altfp arguments or None for the unchanged environment, what it stands for)
ENVS = {
    "default": (None, "casadi's bundled BLAS (OpenBLAS 0.3.24, fixed Core2 kernels), glibc's libm as chosen for this CPU"),
    "libm_nofma": (["--blas", "bundled", "--libm", "nofma"], "libm's non-FMA, non-AVX2 path: a CPU without FMA"),
    "blas_openblas": (["--blas", "openblas", "--libm", "default"], "Debian's OpenBLAS 0.3.21 with this CPU's kernels"),
    "blas_reference": (["--blas", "reference", "--libm", "default"], "the reference (Netlib) BLAS"),
    "ci_alt": (["--blas", "openblas", "--libm", "nofma"], "both: the environment .ci/run reruns the numerics tests in"),
}

TESTS = ["tests/test_ocp_continuation.py", "tests/test_ocp_solves.py", "tests/test_twin.py", "tests/test_ocp_stagecode.py",
         "tests/test_altfp.py"]

ENV_FACTS = r"""
import ctypes, hashlib, json, numpy as np, casadi as ca
x = ca.SX.sym("x", 2)
ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(x)}, {"ipopt.print_level": 0, "print_time": 0})(x0=[1, 1])
b = ctypes.CDLL("libcasadi-tp-openblas.so.0")
cfg = None
if hasattr(b, "openblas_get_config"):
    b.openblas_get_config.restype = ctypes.c_char_p
    cfg = b.openblas_get_config().decode()
    b.openblas_get_corename.restype = ctypes.c_char_p
    cfg += " / core " + b.openblas_get_corename().decode()
else:
    cfg = "reference BLAS (no openblas_get_config)"
f = ctypes.CDLL("libm.so.6").exp; f.restype = ctypes.c_double; f.argtypes = [ctypes.c_double]
xs = np.random.default_rng(0).uniform(-10, 10, 20000)
print(json.dumps({"ipopt_blas": cfg, "shim": hasattr(b, "skiacl_altblas_shim"),
                  "libm_exp_sha256": hashlib.sha256(np.array([f(v) for v in xs]).tobytes()).hexdigest()[:16]}))
"""


def env_command(name: str, cmd: list[str]) -> list[str]:
    """``cmd`` run in environment ``name`` (through .ci/altfp unless it is the default)."""
    args = ENVS[name][0]
    return cmd if args is None else ["bash", str(REPO / ".ci" / "altfp"), *args, "--", *cmd]


def run_tests(name: str, tests: list[str], workdir: Path) -> dict:
    """The numerics tests in environment ``name``: recorded quantities, outcome per test, seconds."""
    rec, junit = workdir / f"{name}.jsonl", workdir / f"{name}.xml"
    env = dict(os.environ, SKIACL_NUMERICS_RECORD=str(rec), SKIACL_CACHE=str(workdir / "cache"))
    t0 = time.perf_counter()
    p = subprocess.run(env_command(name, [sys.executable, "-m", "pytest", "-q", "-m", "numerics", "-p",
                                          "no:cacheprovider", f"--junitxml={junit}", *tests]),
                       cwd=REPO, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    outcomes = {}
    if junit.exists():
        for case in ET.parse(junit).getroot().iter("testcase"):
            test = f"{case.get('classname')}::{case.get('name')}"
            kids = [c.tag for c in case]
            outcomes[test] = ("failed" if {"failure", "error"} & set(kids) else
                              "skipped" if "skipped" in kids else "passed")
    lines = [json.loads(x) for x in rec.read_text().splitlines()] if rec.exists() else []
    summary = [x for x in (p.stdout + p.stderr).splitlines() if re.search(r"\d+ (passed|failed)", x)]
    tail = summary[-1].strip("= ") if summary else (p.stdout + p.stderr).strip()[-500:]
    return {"returncode": p.returncode, "seconds": round(seconds, 1), "outcomes": outcomes, "records": lines,
            "pytest_tail": tail}


def env_facts(name: str) -> dict:
    """Which BLAS IPOPT's plugins bound to and a digest of libm's exp() in environment ``name``."""
    p = subprocess.run(env_command(name, [sys.executable, "-c", ENV_FACTS]), capture_output=True, text=True, cwd=REPO)
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def probe() -> dict:
    """The coarse test problem (tests/conftest.py COARSE): OP_ref and OP_per(0) objectives, and
    the continuation against the direct warm-started solve at the study's perturbation size
    (0.5 deg, default tolerances), at 0.05 and 0.005 deg (tol 1e-10), and with the test's local
    warm start (tol 1e-10, mu_init 1e-9) at 0.05 and 0.5 deg."""
    sys.path.insert(0, str(REPO / "tests"))
    import numpy as np
    from conftest import COARSE
    from test_ocp_continuation import LOCAL, TIGHT, _continuation
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, PerturbedProblem, TrackingData, solve_study_reference
    from skiacl.ocp.records import replace_settings
    quiet = lambda _m: None  # noqa: E731
    model = SkierModel.from_config(None)
    data = TrackingData.from_recording(load_recording(REPO / "data" / "recordings" / "synthetic_landing.csv"))
    ref = solve_study_reference(model, data, OcpSettings.from_dict(COARSE), log=quiet)
    out = {"op_ref_j": ref.record.objective, "op_ref_iterations": ref.record.iterations,
           "op_per_0_j2": ref.base.objective, "op_per_0_iterations": ref.base.iterations, "cases": []}
    base_eps = np.array([[0.5, -0.4, 0.3, 0.2, -0.3, 0.4, 0.1], [-0.3, 0.2, -0.5, 0.3, 0.2, -0.2, 0.3]])
    for label, scale, warm in (("0.5deg_default_tol", 1.0, {}), ("0.05deg_tol1e-10", 0.1, TIGHT),
                               ("0.005deg_tol1e-10", 0.01, TIGHT), ("0.05deg_tol1e-10_mu1e-9", 0.1, LOCAL),
                               ("0.5deg_tol1e-10_mu1e-9", 1.0, LOCAL)):
        s = replace_settings(ref.settings, ipopt_warm=dict(ref.settings.ipopt_warm, **warm))
        direct = PerturbedProblem(model, ref, s, log=quiet)
        cont = PerturbedProblem(model, ref, _continuation(s), log=quiet)
        for k, e in enumerate(base_eps * scale):
            a, b = direct.solve(list(e)).record, cont.solve(list(e)).record
            out["cases"].append({
                "case": f"{label}.eps{k}", "status": [a.status, b.status],
                "j2": [a.objective, b.objective], "j2_rel_diff": abs(b.objective - a.objective) / abs(a.objective),
                "q_max_diff_deg": float(np.degrees(np.max(np.abs(b.X[:model.nq] - a.X[:model.nq])))),
                "peak_acl_n": [a.analysis.peak_acl.tolist(), b.analysis.peak_acl.tolist()],
                "iterations": [a.iterations, b.iterations]})
    return out


def run_probe(name: str, workdir: Path) -> dict:
    out = workdir / f"{name}.probe.json"
    env = dict(os.environ, SKIACL_CACHE=str(workdir / "cache"))
    p = subprocess.run(env_command(name, [sys.executable, __file__, "--probe", "--out", str(out)]), cwd=REPO,
                       env=env, capture_output=True, text=True)
    return json.loads(out.read_text()) if p.returncode == 0 else {"error": (p.stdout + p.stderr)[-2000:]}


def spread(results: dict) -> list[dict]:
    """Per (test, key): the value in each environment, min, max, spread and margin to the bound."""
    table: dict[tuple, dict] = {}
    for env, r in results.items():
        for line in r["records"]:
            row = table.setdefault((line["test"], line["key"]), {"test": line["test"], "key": line["key"],
                                                                 "bound": line["bound"], "kind": line["kind"],
                                                                 "values": {}})
            row["values"][env] = line["value"]
    rows = []
    for row in table.values():
        vals = [v for v in row["values"].values() if isinstance(v, (int, float))]
        if vals:
            row["min"], row["max"] = min(vals), max(vals)
            row["spread"] = row["max"] - row["min"]
            b = row["bound"]
            if isinstance(b, (int, float)) and row["kind"] == "le":
                row["worst_over_bound"] = row["max"] / b if b else None
        rows.append(row)
    return sorted(rows, key=lambda r: (r["test"], r["key"]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", default=",".join(ENVS))
    ap.add_argument("--tests", nargs="*", default=TESTS)
    ap.add_argument("--no-probe", action="store_true")
    ap.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)  # worker: one probe, this env
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "numerics_spread.json"))
    a = ap.parse_args(argv)
    if a.probe:
        Path(a.out).write_text(json.dumps(probe()))
        return 0
    envs = [e.strip() for e in a.envs.split(",") if e.strip()]
    bad = [e for e in envs if e not in ENVS]
    if bad:
        ap.error(f"--envs: unknown environment(s) {bad}; expected some of {list(ENVS)}")
    results, facts, probes = {}, {}, {}
    with tempfile.TemporaryDirectory(prefix="numerics-spread-") as tmp:
        work = Path(tmp)
        for k, env in enumerate(envs, 1):
            facts[env] = env_facts(env)
            print(f"[{k}/{len(envs)}] {env}: {ENVS[env][1]}; {facts[env]}", flush=True)
            results[env] = run_tests(env, a.tests, work)
            r = results[env]
            failed = sorted(t for t, o in r["outcomes"].items() if o == "failed")
            print(f"    tests: {r['pytest_tail']} ({r['seconds']} s)"
                  + (f"; FAILED {failed}" if failed else ""), flush=True)
            if not a.no_probe:
                probes[env] = run_probe(env, work)
                pr = probes[env]
                if "error" not in pr:
                    print(f"    probe: OP_ref J {pr['op_ref_j']:.6g} ({pr['op_ref_iterations']} it), OP_per(0) J2 "
                          f"{pr['op_per_0_j2']:.6g}; " + ", ".join(f"{c['case']} dJ2 {c['j2_rel_diff']:.1e}"
                                                                    for c in pr["cases"]), flush=True)
    rows = spread(results)
    print(f"\n{'test::key':<95} {'bound':>9} {'min':>11} {'max':>11} {'max/bound':>9}")
    for r in rows:
        if "min" in r:
            wb = r.get("worst_over_bound")
            print(f"{r['test'].split('::')[-1][:60] + '::' + r['key']:<95} {str(r['bound']):>9} {r['min']:>11.4g} "
                  f"{r['max']:>11.4g} {'' if wb is None else f'{wb:9.3f}'}")
    out = {
        "what": "spread of the quantities the numerics-marked tests assert on, across floating-point environments on one machine",
        "command": "python bench/numerics_spread.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": {"cpu": _cpu(), "platform": platform.platform(), "python": platform.python_version()},
        "environments": {e: {"description": ENVS[e][1], "altfp_args": ENVS[e][0], **facts[e]} for e in envs},
        "tests": {e: {k: v for k, v in r.items() if k != "records"} for e, r in results.items()},
        "quantities": rows,
        "probe": probes,
    }
    save_json(out, a.out)
    print(f"saved {a.out}")
    return 0


def _cpu() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    sys.exit(main())
