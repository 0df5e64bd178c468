"""The whole Snakemake workflow, end to end, on the tiny config (config/test.yaml), driven by the
real ``snakemake`` CLI in a temporary copy of the workflow (results never land in the repository).

The tiny config (3 landings, 20 ms mesh, 0.06 s after touchdown) is solved for real; some of its
landings converge and some fail (a legitimate *failed* result stored with its status; which ones
is whatever IPOPT does on this coarse, short horizon). So that the analysis is also tested on
included landings, one test marks the stored landings as converged (a doctored copy of the merged
file) and checks that only the analysis reruns and that classification and statistics match an
independent recomputation.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

from skiacl.config import REPO_ROOT

pytestmark = pytest.mark.slow

CONFIG = "config/test.yaml"
VARIANTS = ("base", "low_threshold")  # low_threshold (config/test.yaml sweep) reuses base's solves
FIGURES = ("fig1_model", "fig2_peak_histograms", "fig3ab_posture_boxplots", "fig3cd_medoid_stick_figures",
           "reference_acl", "fig_acl_decomposition")
ANIMATIONS = ("reference", "medoid_injury_prone", "medoid_non_injury_prone")
SOLVE_RULES = {"recording", "reference", "perturbations", "shard", "certify", "merge"}
#: The analysis outputs of both variants (classification, summary, Tables 1 and 2): the targets of
#: the runs that check the analysis without rebuilding every figure and animation.
ANALYSIS_TARGETS = [f"results/{v}/{name}" for v in VARIANTS
                    for name in ("classification.csv", "summary.json", "tables/table1.csv", "tables/table2.csv")]
TIMINGS: dict = {}


def copy_tree(dst: Path) -> Path:
    """The files the workflow needs, copied into ``dst``."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy2(REPO_ROOT / "Snakefile", dst / "Snakefile")
    for d in ("workflow", "config", "profiles", "data"):
        shutil.copytree(REPO_ROOT / d, dst / d, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dst


def snakemake(cwd: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "snakemake", "--directory", str(cwd), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def run(cwd: Path, *args: str, label: str | None = None) -> subprocess.CompletedProcess:
    t0 = time.perf_counter()
    r = snakemake(cwd, "--cores", "2", *args)
    if label:
        TIMINGS[label] = time.perf_counter() - t0
        print(f"\n[timing] {label}: {TIMINGS[label]:.1f} s")
    assert r.returncode == 0, r.stdout[-5000:] + r.stderr[-5000:]
    return r


def job_counts(output: str) -> dict:
    """Rule -> job count from Snakemake's 'Job stats' table."""
    m = re.search(r"Job stats:\n(.*?)\ntotal", output, re.S)
    if not m:
        return {}
    counts = {}
    for line in m.group(1).splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    return counts


@pytest.fixture(scope="module")
def study(tiny_study) -> Path:
    """The tiny study, run once per test session (tests/conftest.py; do not modify: copy it first)."""
    return tiny_study


def copy_study(study: Path, dst: Path) -> Path:
    """A copy of a finished study, with Snakemake's metadata and the files' times."""
    shutil.copytree(study, dst, symlinks=True)
    return dst


# ----------------------------------------------------------------------------- outputs
def test_every_output_exists(study):
    for v in VARIANTS:
        r = study / "results" / v
        for name in ("recording.json", "classification.csv", "summary.json"):
            assert (r / name).is_file(), name
        for t in ("table1", "table2"):
            for ext in ("csv", "md", "tex"):
                assert (r / "tables" / f"{t}.{ext}").stat().st_size > 0
        for f in FIGURES:
            for ext in ("pdf", "png", "caption.txt"):
                assert (r / "figures" / f"{f}.{ext}").stat().st_size > 0, (v, f, ext)
            assert "SYNTHETIC" in (r / "figures" / f"{f}.caption.txt").read_text()
        for a in ANIMATIONS:
            assert (r / "animations" / f"{a}.gif").stat().st_size > 0, (v, a)
            assert (r / "animations" / f"{a}.gif.html").stat().st_size > (r / "animations" / f"{a}.gif").stat().st_size
            assert "SYNTHETIC" in (r / "animations" / f"{a}.gif.caption.txt").read_text()
        assert (r / "medoids.json").is_file()
        # the decomposition's peaks with their mesh error (refinement is on in the tiny study)
        dec = (r / "figures" / "fig_acl_decomposition.caption.txt").read_text()
        assert re.search(r"OP_ref \(tracking\): (right|left) knee peak \d+ N ± \d+ \(mesh error\)", dec), dec
        assert dec.count("medoid): ") == len(re.findall(r"medoid\): (right|left) knee peak \d+ N ± \d+ \(mesh error\)", dec))
        risk = json.loads((r / "risk.json").read_text())  # the tiny study: too few landings to fit
        assert risk["components"][0] == "eps_trunk" and risk["all"]["n"] >= 0 and risk["synthetic_recording"]
        assert "SYNTHETIC" in (r / "figures" / "fig_risk.caption.txt").read_text()
        assert (r / "tables" / "risk.md").read_text().startswith("**SYNTHETIC") and (r / "tables" / "risk.csv").is_file()
    base = study / "results" / "base"
    for name in ("reference.h5", "reference.json", "perturbations.csv", "landings.h5", "shards/shard_0.h5",
                 "shards/shard_1.h5", "benchmarks/reference.tsv", "benchmarks/shard_0.tsv"):
        assert (base / name).is_file(), name
    assert not (study / "results" / "low_threshold" / "landings.h5").exists()  # reused, not re-solved
    for name in ("sweep.csv", "sweep.md", "fig_sweep.pdf", "fig_sweep.png", "paired.json", "fig_paired.png",
                 "paired.csv", "paired.md"):
        assert (study / "results" / "sweep" / name).stat().st_size > 0
    paired = json.loads((study / "results/sweep/paired.json").read_text())
    low = paired["variants"]["low_threshold"]  # the same landings at 1000 N: nothing ceases to be injury prone
    assert low["became_non_injury_prone"] == [] and low["table"]["base_only"] == 0
    assert low["peak_difference"]["hl_shift"] in (0.0, None)  # the same solves: the same peaks
    rec = json.loads((base / "recording.json").read_text())
    assert rec["synthetic"] is True and rec["sampling_rate_hz"] == pytest.approx(200.0)
    assert rec["touchdown_s"] > rec["start_s"]


def test_shard_logs_name_each_landing(study):
    log = (study / "results/base/logs/shard_1.log").read_text()
    assert "landing 1 of 1 (global index 2):" in log
    assert "iterations" in log and re.search(r"\d+\.\d s", log)
    log0 = (study / "results/base/logs/shard_0.log").read_text()
    assert "landing 2 of 2 (global index 1):" in log0
    assert "OMP_NUM_THREADS=1" in log0
    # the Snakefile starts every job with resources.environment (the schema's default malloc
    # tunables; the shell's own value would win, and the tests' shell sets none)
    if "GLIBC_TUNABLES" not in os.environ:
        from skiacl.config import STUDY_SCHEMA_FILE, section_defaults
        want = section_defaults(STUDY_SCHEMA_FILE, "resources")["environment"]["GLIBC_TUNABLES"]
        assert f"GLIBC_TUNABLES={want}" in log0


def test_merged_file_and_provenance(study):
    from skiacl.study.store import read_landings, read_provenance
    base = study / "results/base"
    df = read_landings(base / "landings.h5")
    assert df["index"].tolist() == [0, 1, 2]
    assert set(df["status"]) <= {"converged", "acceptable", "failed"}
    prov = read_provenance(base / "landings.h5")
    assert prov["index_start"] == 0 and prov["index_stop"] == 3
    assert prov["root_seed"] == 20190101
    cfg = json.loads(prov["config"])
    assert cfg["study"] == {"n": 3, "seed": 20190101, "sd_deg": {"ankle": 5.2, "hip": 9.4, "knee": 8.7, "trunk": 9.2},
                            "audit": {"fraction": 0.0, "min_landings": 0,
                                      "starts": ["kinematic", "reference", "adaptive"]}}
    assert "shard_size" not in json.dumps(cfg) and "threshold" not in cfg["study"]
    for s in (0, 1):
        p = read_provenance(base / f"shards/shard_{s}.h5")
        assert (p["index_start"], p["index_stop"]) == [(0, 2), (2, 3)][s]
        assert p["config_hash"] == prov["config_hash"]
    # perturbations: one stream per global index
    from skiacl.study.perturbations import perturbation
    eps = pd.read_csv(base / "perturbations.csv", float_precision="round_trip")
    sd = {"trunk": 9.2, "hip": 9.4, "knee": 8.7, "ankle": 5.2}
    for i in range(3):
        np.testing.assert_array_equal(eps.iloc[i, 1:].to_numpy(float), perturbation(20190101, i, sd))
        np.testing.assert_array_equal(df.filter(like="eps_").iloc[i].to_numpy(float), perturbation(20190101, i, sd))


# ----------------------------------------------------------------------------- analysis
def check_classification(tree: Path, variant: str, threshold: float) -> pd.DataFrame:
    """classification.csv and summary.json equal the threshold applied to the stored peaks."""
    from skiacl.study.store import read_landings
    r = tree / "results" / variant
    df = read_landings(tree / "results/base/landings.h5")
    c = pd.read_csv(r / "classification.csv")
    assert c["index"].tolist() == df["index"].tolist()
    ok = df["status"].isin(["converged", "acceptable"]).to_numpy()
    peak = np.maximum(df["peak_acl_r"].to_numpy(), df["peak_acl_l"].to_numpy())
    prone = ok & (peak > threshold)
    np.testing.assert_array_equal(c["included"].to_numpy(bool), ok)
    np.testing.assert_array_equal(c["injury_prone"].to_numpy(bool), prone)
    leg = np.where(df["peak_acl_r"] >= df["peak_acl_l"], "r", "l")
    assert all(c["peak_leg"][ok] == leg[ok])
    s = json.loads((r / "summary.json").read_text())
    assert s["threshold"] == threshold
    assert s["n_total"] == len(df) and s["n_included"] == int(ok.sum()) and s["n_failed"] == int((~ok).sum())
    assert s["n_injury_prone"] == int(prone.sum())
    assert s["n_converged"] == int((df["status"] == "converged").sum())
    # solved after the fallback: a homotopy step (refinement levels are entries too, not retries)
    assert s["n_retried"] == int(sum(any(x.startswith("homotopy") for x in a.split(";")) for a in df["attempts"][ok]))
    # config/test.yaml refines every landing once (10 ms on its impact window): each included
    # landing carries a numerical error bar, and the fraction's numerical bounds hold the flags
    # (a landing whose refined solve failed keeps level 0, has no estimate and counts as uncertain)
    err_r, err_l = df["peak_error_r"].to_numpy(), df["peak_error_l"].to_numpy()
    known = np.isfinite(err_r) & np.isfinite(err_l)
    assert set(df["mesh_levels"]) <= {0, 1}
    np.testing.assert_array_equal(known[ok], (df["mesh_levels"] == 1).to_numpy()[ok])
    lo = np.maximum(df["peak_acl_r"] - err_r, df["peak_acl_l"] - err_l).to_numpy()
    hi = np.maximum(df["peak_acl_r"] + err_r, df["peak_acl_l"] + err_l).to_numpy()
    unc = ok & ((known & (lo <= threshold) & (hi > threshold)) | ~known)
    np.testing.assert_array_equal(c["numerically_uncertain"].to_numpy(bool), unc)
    assert s["numerical_error_estimated"] and s["n_numerically_uncertain"] == int(unc.sum())
    # the failed landings count both ways in the bounds (0.9.0): as not prone low, as prone high
    assert s["n_injury_prone_numerical_low"] == int((prone & ~unc).sum())
    assert s["n_injury_prone_numerical_high"] == int((prone | unc | ~ok).sum())
    assert s["n_failed_in_bounds"] == int((~ok).sum())
    if ok.any():
        from scipy.stats import binomtest
        ci = binomtest(int(prone.sum()), int(ok.sum())).proportion_ci(0.95, method="exact")
        assert s["fraction"] == pytest.approx(prone.sum() / ok.sum())
        assert (s["ci_low"], s["ci_high"]) == pytest.approx((ci.low, ci.high))
    else:
        assert s["fraction"] is None
    return c


def posture_vars(df: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Posture variables at IGC recomputed from the merged file's columns (independent code)."""
    ok = df["status"].isin(["converged", "acceptable"])
    d = df[ok].copy()
    right = d["peak_acl_r"] >= d["peak_acl_l"]
    out = pd.DataFrame({"trunk": d["igc_trunk"], "peak": np.maximum(d["peak_acl_r"], d["peak_acl_l"])})
    out["prone"] = out["peak"] > threshold
    for j in ("hip", "knee", "ankle"):
        p = np.where(right, d[f"igc_{j}_r"], d[f"igc_{j}_l"])
        cl = np.where(right, d[f"igc_{j}_l"], d[f"igc_{j}_r"])
        out[f"{j}_p"], out[f"{j}_cl"], out[f"{j}_diff"] = p, cl, p - cl
    return out


def check_statistics(tree: Path, variant: str, threshold: float) -> None:
    """Table 1 and Table 2 equal an independent scipy computation from the merged file."""
    from scipy.stats import mannwhitneyu, spearmanr

    from skiacl.study.store import read_landings
    df = read_landings(tree / "results/base/landings.h5")
    pv = posture_vars(df, threshold)
    t1 = pd.read_csv(tree / "results" / variant / "tables/table1.csv")
    t2 = pd.read_csv(tree / "results" / variant / "tables/table2.csv")
    names = ["trunk", "hip_p", "knee_p", "ankle_p", "hip_cl", "knee_cl", "ankle_cl", "hip_diff", "knee_diff",
             "ankle_diff"]
    assert t1["variable"].tolist() == names and t2["variable"].tolist() == names
    for _, row in t1.iterrows():
        v = row["variable"]
        groups = {"injury_prone": pv[pv["prone"]][v].dropna().to_numpy(),
                  "non_injury_prone": pv[~pv["prone"]][v].dropna().to_numpy()}
        for g, x in groups.items():
            assert row[f"n_{g}"] == x.size
            if x.size:
                q1, med, q3 = np.percentile(x, [25, 50, 75])
                assert (row[f"median_{g}"], row[f"q1_{g}"], row[f"q3_{g}"]) == pytest.approx((med, q1, q3), rel=1e-9)
            else:
                assert np.isnan(row[f"median_{g}"])
        a, b = groups["injury_prone"], groups["non_injury_prone"]
        if a.size >= 2 and b.size >= 2:
            res = mannwhitneyu(a, b, alternative="two-sided")
            assert (row["U"], row["p"]) == pytest.approx((res.statistic, res.pvalue), rel=1e-9)
        else:
            assert np.isnan(row["p"])
    for _, row in t2.iterrows():
        v = row["variable"]
        ok = pv[v].notna() & pv["peak"].notna()
        x, y = pv[v][ok].to_numpy(), pv["peak"][ok].to_numpy()
        assert row["n"] == x.size
        if x.size >= 3 and np.ptp(x) > 0 and np.ptp(y) > 0:
            res = spearmanr(x, y)
            assert (row["rho"], row["p"]) == pytest.approx((res.statistic, res.pvalue), rel=1e-9)
        else:
            assert np.isnan(row["rho"])


@pytest.mark.parametrize("variant,threshold", [("base", 2000.0), ("low_threshold", 1000.0)])
def test_classification_and_statistics_match_the_merged_file(study, variant, threshold):
    check_classification(study, variant, threshold)
    check_statistics(study, variant, threshold)


def test_analysis_of_included_landings_reruns_no_solve(study, tmp_path):
    """Mark the stored landings converged (a doctored copy): re-running the workflow reruns only the
    analysis (nothing is solved again), and classification and tables match independent code. The
    whole workflow is planned (dry run: no solve among its jobs); the run builds the analysis
    outputs (ANALYSIS_TARGETS: classify and statistics of both variants, and nothing else), not
    every figure and animation after them."""
    tree = copy_study(study, tmp_path / "doctored")
    merged = tree / "results/base/landings.h5"
    with h5py.File(merged, "r+") as f:
        n = f["landings/status"].shape[0]
        f["landings/status"][...] = np.array(["converged"] * n, dtype=object)
        igc = f["landings/igc_posture"][()]
        assert np.isfinite(igc).all(), "the tiny solves should touch down (IGC posture defined)"
    dry = snakemake(tree, "-n", "--cores", "2", "--configfile", CONFIG)
    assert dry.returncode == 0, dry.stderr[-3000:]
    planned = job_counts(dry.stdout + dry.stderr)
    assert planned and not (set(planned) & SOLVE_RULES), planned
    assert {"classify", "statistics", "fig_peak_histograms", "sweep"} <= set(planned)
    r = run(tree, *ANALYSIS_TARGETS, "--configfile", CONFIG, label="analysis rerun on doctored landings")
    assert job_counts(r.stdout + r.stderr) == {"classify": 2, "statistics": 2}, r.stdout[-3000:]
    for variant, threshold in (("base", 2000.0), ("low_threshold", 1000.0)):
        c = check_classification(tree, variant, threshold)
        assert c["included"].all()
        check_statistics(tree, variant, threshold)
    t2 = pd.read_csv(tree / "results/base/tables/table2.csv")
    assert np.isfinite(t2["rho"]).any()  # Spearman on 3 included landings is computed


# ----------------------------------------------------------------------------- reproducibility
def test_perturbations_and_results_do_not_depend_on_shard_size(study, tmp_path):
    """shard_size 1 instead of 2: three shards, same perturbations, same per-landing results; and
    neither the reference nor the perturbation table is recomputed (the shard size is not in their
    params)."""
    from skiacl.study.store import read_landings, read_provenance
    tree = copy_study(study, tmp_path / "shard1")
    cfg = yaml.safe_load((tree / CONFIG).read_text())
    cfg["study"]["shard_size"] = 1
    (tree / "config/shard1.yaml").write_text(yaml.safe_dump(cfg))
    args = ("results/base/landings.h5", "--configfile", "config/shard1.yaml")  # --configfile takes many
    dry = snakemake(tree, "-n", "--cores", "2", *args)
    assert dry.returncode == 0, dry.stderr[-3000:]
    planned = job_counts(dry.stdout + dry.stderr)
    assert planned.get("shard") == 3 and planned.get("merge") == 1, planned
    assert not ({"reference", "perturbations", "recording"} & set(planned)), planned
    run(tree, *args, label="shard_size 1: 3 shards + merge")
    for k in range(3):
        p = read_provenance(tree / f"results/base/shards/shard_{k}.h5")
        assert (p["index_start"], p["index_stop"]) == (k, k + 1)
    a = read_landings(study / "results/base/landings.h5")
    b = read_landings(tree / "results/base/landings.h5")
    eps = [c for c in a if c.startswith("eps_")]
    np.testing.assert_array_equal(a[eps].to_numpy(), b[eps].to_numpy())
    assert a["status"].tolist() == b["status"].tolist()
    assert a["iterations"].tolist() == b["iterations"].tolist()
    np.testing.assert_allclose(b["objective"], a["objective"], rtol=1e-9)
    assert (tree / "results/base/perturbations.csv").read_bytes() == \
        (study / "results/base/perturbations.csv").read_bytes()


def test_certification_runs_on_the_stored_shards_and_solves_nothing_else(study, tmp_path):
    """study.certify turned on over the finished tiny study: only the certify jobs (one per shard)
    and the merge run, no shard is solved again (certification is not in the shards' params). The
    band is widened to hold every converged landing, so each is solved again from the kinematic
    start (the warm start from OP_per(0); the branch starts from OP_ref's trajectory, so a
    ``reference`` start would repeat it and is not solved). Checked as properties of what IPOPT returned on this machine, not as numbers: the
    certified landings are exactly those the band rule picks from the shards' rows; each keeps
    the branch's and the start's entries, and reports the lower J2 by the audit's rule; every
    other landing is stored exactly as its shard holds it."""
    from skiacl.ocp.certify import SAME_J2
    from skiacl.study.certify import parse_certify
    from skiacl.study.store import read_landings
    tree = copy_study(study, tmp_path / "certify")
    cfg = yaml.safe_load((tree / CONFIG).read_text())
    # (failed landings are not solved from the starts here: that path is tested with stand-ins in
    # tests/test_certify.py, and the tiny study's failed landings would cost CI a cold solve each)
    cfg["study"]["certify"] = {"enabled": True, "band": [0.0, 1000.0], "starts": ["kinematic"], "failed": False}
    (tree / "config/certify.yaml").write_text(yaml.safe_dump(cfg))
    args = ("results/base/landings.h5", "--configfile", "config/certify.yaml")
    r = run(tree, *args, label="certification of the tiny study: 2 certify jobs + merge")
    assert job_counts(r.stdout + r.stderr) == {"certify": 2, "merge": 1}, r.stdout[-3000:]
    shards = pd.concat([read_landings(study / f"results/base/shards/shard_{k}.h5") for k in (0, 1)],
                       ignore_index=True)
    df = read_landings(tree / "results/base/landings.h5")
    ok = shards["status"].isin(["converged", "acceptable"])
    assert df["certified"].tolist() == ok.tolist()
    for j in range(len(df)):
        if not ok[j]:
            for col in shards.columns:
                assert str(df.loc[j, col]) == str(shards.loc[j, col]), (j, col)
            continue
        sols, chosen = parse_certify(df.loc[j, "attempts"])
        assert list(sols) == ["branch", "kinematic"]
        assert sols["branch"]["j2"] == pytest.approx(shards.loc[j, "objective"], rel=1e-9)
        kin_ok = sols["kinematic"]["status"] in ("converged", "acceptable")
        lower = kin_ok and sols["kinematic"]["j2"] < sols["branch"]["j2"] * (1 - SAME_J2)
        assert chosen == ("kinematic" if lower else "branch")
        assert df.loc[j, "objective"] == pytest.approx(sols[chosen]["j2"], rel=1e-9)
        assert df.loc[j, "iterations"] >= shards.loc[j, "iterations"]
    log = (tree / "results/base/logs/certify_0.log").read_text()
    assert re.search(r"certification of .*shard_0\.h5: \d of 2 landings", log)


def test_changing_a_figure_or_analysis_setting_reruns_no_solve(study, tmp_path):
    """Editing figures.* plans only figure jobs; editing the threshold plans only the analysis."""
    tree = copy_study(study, tmp_path / "settings")
    cfg = yaml.safe_load((tree / CONFIG).read_text())
    for name, change, allowed in (
            ("dpi", {"figures": {"dpi": 90}}, {"fig_model", "fig_peak_histograms", "fig_posture_boxplots",
                                               "fig_medoid_stick_figures", "fig_reference_acl", "fig_convergence",
                                               "fig_acl_decomposition", "sweep", "risk_model", "compare_variants",
                                               "all"}),
            ("threshold", {"study": {"threshold": 1500.0}}, {"classify", "statistics", "fig_peak_histograms",
                                                            "fig_posture_boxplots", "fig_medoid_stick_figures",
                                                            "fig_reference_acl", "fig_convergence", "medoids",
                                                            "coherence", "fig_acl_decomposition",
                                                            "animate_reference",
                                                            "animate_medoid", "export_medoids", "sweep", "risk_model",
                                                            "compare_variants", "all"})):
        (tree / f"config/{name}.yaml").write_text(yaml.safe_dump({**cfg, **{k: {**cfg.get(k, {}), **v}
                                                                            for k, v in change.items()}}))
        dry = snakemake(tree, "-n", "--cores", "2", "--configfile", f"config/{name}.yaml")
        assert dry.returncode == 0, dry.stderr[-3000:]
        planned = job_counts(dry.stdout + dry.stderr)
        assert planned and set(planned) <= allowed, (name, planned)


# ----------------------------------------------------------------------------- report, lint, config
def test_report(study, tmp_path):
    out = tmp_path / "report.html"
    t0 = time.perf_counter()
    r = snakemake(study, "--configfile", CONFIG, "--report", str(out))
    TIMINGS["report"] = time.perf_counter() - t0
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    html = out.read_text(encoding="utf-8", errors="replace")
    assert out.stat().st_size > 10_000 and "<html" in html.lower()
    assert "SYNTHETIC" in html


def test_lint_with_the_test_config(tmp_path):
    tree = copy_tree(tmp_path / "lint")
    r = snakemake(tree, "--lint", "--configfile", CONFIG)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Congratulations" in r.stdout + r.stderr


@pytest.mark.parametrize("bad,key", [
    ({"study": {"n": 0}}, "study.n"),
    ({"study": {"sd_deg": {"knee": -1.0}}}, "study.sd_deg.knee"),
    ({"study": {"shard_size": "two"}}, "study.shard_size"),
    ({"study": {"thresold": 2000}}, "study.thresold"),
    ({"sweep": {"v1": {"ocp": {"mesh_step": -0.01}}}}, "ocp.mesh_step"),
])
def test_bad_config_fails_before_any_solve(tmp_path, bad, key):
    tree = copy_tree(tmp_path / "bad")
    (tree / "config/bad.yaml").write_text(yaml.safe_dump(bad))
    r = snakemake(tree, "--cores", "2", "--configfile", CONFIG, "config/bad.yaml", timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert key in out, out[-3000:]
    if "sweep" in bad:
        assert "sweep variant 'v1'" in out
    assert not (tree / "results").exists()  # failed while parsing: no job ran


def test_report_timings(study):
    """Not a check: prints the timings measured in this module (see docs/guide/cost.md)."""
    print("\n" + "\n".join(f"[timing] {k}: {v:.1f} s" for k, v in TIMINGS.items()))
