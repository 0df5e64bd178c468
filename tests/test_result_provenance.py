"""House rule: every result file carries its provenance. The analysis results (summary.json,
risk.json, paired.json) carry a ``provenance`` block that goes back, file by file, to the solves'
own provenance (config hash, seed, commit); the figures carry the version and commit in their
metadata. Checked on fake shards through the jobs' own functions."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
from PIL import Image

from skiacl import __version__
from skiacl.config.provenance import git_commit
from skiacl.jobs.analysis import run_classify
from skiacl.jobs.risk import run_compare_variants, run_risk_model
from skiacl.study.store import write_shard
from study_fakes import fake_result


def _study(tmp_path, name: str, seed: int):
    d = tmp_path / name
    d.mkdir()
    prov = {"config": '{"study":{"seed":20190101}}', "config_hash": f"hash-{name}", "root_seed": 20190101,
            "git_commit": "solves-commit"}
    landings = write_shard(d / "landings.h5", [fake_result(i, seed=seed) for i in range(8)], prov, index_range=(0, 8))
    ref = d / "reference.json"
    ref.write_text(json.dumps({"status": "converged", "return_status": "Solve_Succeeded", "synthetic_recording": True}))
    out_csv, out_json = d / "classification.csv", d / "summary.json"
    run_classify(landings, ref, out_csv, out_json, acl_threshold_n=2000.0, confidence=0.95, variant=name,
                 log=lambda m: None)
    return out_csv, out_json


def test_summary_risk_and_paired_json_chain_back_to_the_solves(tmp_path):
    csv_b, sum_b = _study(tmp_path, "base", 0)
    csv_v, sum_v = _study(tmp_path, "var", 3)
    s = json.loads(sum_b.read_text())["provenance"]
    assert s["skiacl_version"] == __version__ and s["git_commit"] == git_commit()
    assert s["settings"] == {"confidence": 0.95, "landings_from_variant": "base", "threshold": 2000.0, "variant": "base"}
    land = s["sources"]["landings"]
    assert land["file"] == "landings.h5" and len(land["sha256"]) == 64
    assert land["provenance"]["config_hash"] == "hash-base" and int(land["provenance"]["root_seed"]) == 20190101
    assert s["sources"]["reference"]["provenance"] is None  # a JSON without its own block: its checksum only
    rec = tmp_path / "recording.json"
    rec.write_text(json.dumps({"synthetic": True}))
    r = run_risk_model(csv_b, rec, tmp_path / "risk.json", tmp_path / "fig_risk.pdf", tmp_path / "fig_risk.txt",
                       confidence=0.95, seed=7, dpi=40, log=lambda m: None, summary_json=sum_b)
    chain = json.loads((tmp_path / "risk.json").read_text())["provenance"]
    assert chain == json.loads(json.dumps(r["provenance"]))
    assert chain["settings"]["seed"] == 7
    assert chain["sources"]["summary"]["provenance"]["sources"]["landings"]["provenance"]["config_hash"] == "hash-base"
    run_compare_variants([csv_b, csv_v], ["base", "var"], {"base": 2000.0, "var": 2000.0}, rec, tmp_path / "paired.json",
                         tmp_path / "fig_paired.pdf", tmp_path / "fig_paired.txt", noise_floor=None, confidence=0.95,
                         dpi=40, log=lambda m: None, summary_jsons=[sum_b, sum_v])
    p = json.loads((tmp_path / "paired.json").read_text())["provenance"]
    assert set(p["sources"]) == {"classification_base", "classification_var", "summary_base", "summary_var"}
    assert p["sources"]["summary_var"]["provenance"]["sources"]["landings"]["provenance"]["config_hash"] == "hash-var"
    # the figures name the software and commit that drew them
    creator = f"skiacl {__version__} (git {git_commit()})"
    with Image.open(tmp_path / "fig_risk.png") as im:
        assert im.info.get("Software") == creator
    pdf = (tmp_path / "fig_paired.pdf").read_bytes()  # a PDF string escapes its parentheses
    assert f"/Creator (skiacl {__version__} \\(git {git_commit()}\\))".encode() in pdf
    assert np.isfinite(pd.read_csv(csv_b)["peak_acl_max"]).any()
