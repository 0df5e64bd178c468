"""What a workflow job pays before it does its work: importing its rule body's module, and reading YAML.

In one run, for each rule-body module ``skiacl.jobs.<name>``, the wall time of a fresh
``python -c "import skiacl.jobs.<name>"`` (median of ``--repeats``, default 5) in two trees:
``before``, a git worktree of ``--before`` (default 6c4a800, before issue 34 item 7), and
``after``, this checkout's working tree (or a worktree of ``--after REV``, so that the figures
belong to one commit however dirty the working tree is). The two trees' imports alternate, so a
busy machine slows both alike. Also the heavy packages each module imports (seaborn, statsmodels,
scikit-learn, ...), and two baselines: ``python -c pass`` and ``import snakemake.script`` (what
Snakemake's script preamble imports in every job, whatever the module).

Then the time to parse config/config.yaml + config/model.yaml (and the study schema, which
every job reads for the ocp defaults) with PyYAML's pure-Python ``SafeLoader`` and with libyaml's
``CSafeLoader``, plain and with skiacl's strict rules (:func:`skiacl.config.yamlio.strict_loader`,
what :func:`~skiacl.config.yamlio.load_yaml` uses), median of ``--yaml-repeats`` (default 20).

Prints a table and writes bench/results/job_overhead.json (versions, git commit; no machine
paths). Light: a few hundred interpreter start-ups, no solve. Run:
    OMP_NUM_THREADS=1 python bench/job_overhead.py --after HEAD
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import yaml

from skiacl.config.provenance import git_commit, package_versions
from skiacl.config.yamlio import parse_yaml, strict_loader

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "bench" / "results" / "job_overhead.json"
#: packages a job pays for (about 0.2-1 s each) and whether its module imports them
HEAVY = ("matplotlib", "seaborn", "scipy.stats", "sklearn", "statsmodels", "firthmodels", "scipy", "pandas",
         "h5py", "casadi", "PIL", "jsonschema")
YAML_FILES = ("config/config.yaml", "config/model.yaml", "config/schema/config.schema.yaml")
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout.strip()


@contextlib.contextmanager
def worktree(rev: str):
    """A detached git worktree of ``rev`` in a temporary directory, removed afterwards."""
    path = Path(tempfile.mkdtemp(prefix="job_overhead_")) / "tree"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(path), rev],
                   check=True, capture_output=True, text=True)
    try:
        yield path
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(path)], capture_output=True)
        with contextlib.suppress(OSError):
            path.parent.rmdir()


def job_modules(tree: Path) -> list[str]:
    return sorted(f"skiacl.jobs.{p.stem}" for p in (tree / "src" / "skiacl" / "jobs").glob("*.py")
                  if p.stem != "__init__")


def run_python(tree: Path | None, code: str) -> tuple[float, str]:
    """(wall seconds, stdout) of a fresh interpreter running ``code`` with ``tree``'s src first
    on the path (None: no skiacl tree, for the baselines)."""
    env = dict(ENV)
    if tree is not None:
        env["PYTHONPATH"] = str(tree / "src")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=str(tree or REPO))
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{code!r} failed in {tree}: {r.stderr[-1500:]}")
    return dt, r.stdout


def heavy_imports(tree: Path, module: str) -> tuple[list[str], str]:
    """The :data:`HEAVY` packages ``module`` imports, and the file skiacl was imported from (to
    check that the tree's source, not the installed one, was measured)."""
    code = (f"import sys, json, {module}, skiacl; print(json.dumps([[m for m in {list(HEAVY)!r} if m in sys.modules], "
            "skiacl.__file__]))")
    _, out = run_python(tree, code)
    mods, origin = json.loads(out.splitlines()[-1])
    return mods, origin


def median_ms(samples: list[float]) -> float:
    return round(1e3 * statistics.median(samples), 1)


def measure_imports(trees: dict[str, Path], repeats: int) -> tuple[dict, dict]:
    modules = sorted(set().union(*(job_modules(t) for t in trees.values())))
    result: dict = {m: {} for m in modules}
    for m in modules:  # one untimed import per tree first: bytecode compiled, files in the page cache
        for label, tree in trees.items():
            if m in job_modules(tree):
                mods, origin = heavy_imports(tree, m)
                if not Path(origin).resolve().is_relative_to(tree.resolve()):
                    raise RuntimeError(f"{m} in {label} was imported from {origin}, not from {tree}")
                result[m][label] = {"heavy_imports": mods, "samples_s": []}
    baselines = {"python -c pass": ("pass", []), "import snakemake.script": ("import snakemake.script", [])}
    run_python(None, "import snakemake.script")
    for _ in range(repeats):
        for name, (code, samples) in baselines.items():
            samples.append(run_python(None, code)[0])
        for m in modules:
            for label, tree in trees.items():
                if label in result[m]:
                    result[m][label]["samples_s"].append(run_python(tree, f"import {m}")[0])
    for m in modules:
        for rec in result[m].values():
            rec["median_ms"] = median_ms(rec["samples_s"])
            rec["samples_s"] = [round(s, 4) for s in rec["samples_s"]]
    base = {name: {"median_ms": median_ms(s), "samples_s": [round(x, 4) for x in s]}
            for name, (_, s) in baselines.items()}
    return result, base


def measure_yaml(repeats: int) -> dict:
    loaders = {"SafeLoader": yaml.SafeLoader, "CSafeLoader": yaml.CSafeLoader,
               "strict SafeLoader": strict_loader(yaml.SafeLoader), "strict CSafeLoader": strict_loader(yaml.CSafeLoader)}
    texts = {f: (REPO / f).read_text(encoding="utf-8") for f in YAML_FILES}
    out: dict = {"files": {}, "repeats": repeats}
    for f, text in texts.items():
        trees = {name: parse_yaml(text, L) for name, L in loaders.items()}
        assert trees["strict SafeLoader"] == trees["strict CSafeLoader"], f  # same tree from both parsers
        row = {"bytes": len(text.encode())}
        for name, L in loaders.items():
            samples = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                parse_yaml(text, L)
                samples.append(time.perf_counter() - t0)
            row[name] = round(1e3 * statistics.median(samples), 2)
        out["files"][f] = row
    pair = YAML_FILES[:2]
    out["config_plus_model_ms"] = {name: round(sum(out["files"][f][name] for f in pair), 2) for name in loaders}
    py, c = out["config_plus_model_ms"]["strict SafeLoader"], out["config_plus_model_ms"]["strict CSafeLoader"]
    out["config_plus_model_speedup"] = round(py / c, 1) if c else None
    return out


def versions() -> dict:
    out = package_versions()
    for pkg in ("pyyaml", "matplotlib", "seaborn", "statsmodels", "scikit-learn", "firthmodels", "jsonschema"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    out["libyaml"] = getattr(yaml, "__with_libyaml__", False)
    return out


def print_table(imports: dict, base: dict, yml: dict) -> None:
    print(f"{'module':28s} {'before ms':>10s} {'after ms':>9s} {'saved':>7s}  heavy imports before -> after")
    for m, rec in imports.items():
        b, a = rec.get("before"), rec.get("after")
        bm = f"{b['median_ms']:.0f}" if b else "-"
        am = f"{a['median_ms']:.0f}" if a else "-"
        saved = f"{b['median_ms'] - a['median_ms']:.0f}" if a and b else "-"
        hb = ",".join(b["heavy_imports"]) if b else "-"
        ha = ",".join(a["heavy_imports"]) if a else "-"
        print(f"{m:28s} {bm:>10s} {am:>9s} {saved:>7s}  {hb} -> {ha}")
    for name, rec in base.items():
        print(f"{name:28s} {rec['median_ms']:>10.0f}  (baseline, no skiacl)")
    print()
    names = list(yml["config_plus_model_ms"])
    print(f"{'YAML file (median ms)':36s}" + "".join(f"{n:>20s}" for n in names))
    for f, row in yml["files"].items():
        print(f"{f:36s}" + "".join(f"{row[n]:>20.2f}" for n in names))
    print(f"{'config.yaml + model.yaml':36s}" + "".join(f"{yml['config_plus_model_ms'][n]:>20.2f}" for n in names))
    print(f"strict CSafeLoader is {yml['config_plus_model_speedup']}x faster than strict SafeLoader on the two")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", default="6c4a800", help="git revision measured as 'before' (a worktree)")
    ap.add_argument("--after", default=None, help="git revision measured as 'after' (default: this working tree)")
    ap.add_argument("--repeats", type=int, default=5, help="imports per module and tree (median)")
    ap.add_argument("--yaml-repeats", type=int, default=20, help="parses per YAML file and loader (median)")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    # the revisions resolved once, before anything is measured (a branch may move meanwhile)
    commit = git_commit()
    before_commit = _git("rev-parse", args.before)
    after_commit = _git("rev-parse", args.after) if args.after else commit
    with contextlib.ExitStack() as stack:
        trees = {"before": stack.enter_context(worktree(before_commit))}
        trees["after"] = stack.enter_context(worktree(after_commit)) if args.after else REPO
        imports, base = measure_imports(trees, args.repeats)
    yml = measure_yaml(args.yaml_repeats)
    out = {
        "benchmark": "job_overhead",
        "what": "wall time of a fresh `python -c 'import skiacl.jobs.<m>'` (median of repeats, ms) at two "
                "revisions measured in one run, imports alternating; YAML parse times (median, ms)",
        "versions": versions(),
        "git_commit": commit,
        "before": {"rev": args.before, "commit": before_commit},
        "after": {"rev": args.after or "working tree", "commit": after_commit},
        "repeats": args.repeats,
        "cpu_count": os.cpu_count(),
        "loadavg_start_end": [round(load0[0], 2), round(os.getloadavg()[0], 2)],
        "imports": imports,
        "baselines": base,
        "yaml": yml,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print_table(imports, base, yml)
    sys.path.insert(0, str(Path(__file__).parent))
    from benchio import save_json
    save_json(out, args.out)  # atomic, no machine paths
    print(f"wrote {args.out}")
    return out


if __name__ == "__main__":
    main()
