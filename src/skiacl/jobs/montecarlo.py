"""Rules of ``workflow/rules/montecarlo.smk``: the perturbations (``perturbations``), the sharded
OP_per solves (``shard``), their certification (``certify``) and the merge (``merge``), Step 2 of
the study; plus :func:`solve_landing`, one landing solved again as its shard job solved it."""
from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import h5py
import numpy as np
import pandas as pd

from .. import __version__
from ..config import config_hash, software_versions
from ..config.provenance import provenance
from ..fileio import sha256_file
from ..model import SkierModel
from ..ocp import OcpSettings, PerturbedProblem
from ..ocp.certify import (Branch, Choice, certified_landing, certify as certify_one, j2_screen,
                           needs_certification)
from ..ocp.diagnose import diagnose_failure
from ..ocp.refine import RefinementSettings
from ..ocp.io import load_reference
from ..ocp.multistart import Auditor
from ..ocp.records import OK_STATUS
from ..ocp.settings import POSTURE
from ..study.audit import audit_sample
from ..study.perturbations import draw_perturbations, perturbation, perturbation_table
from ..study.store import (content_hash, merge_shards, read_landings, read_provenance, rewrite_shard,
                           verify_content, write_shard)
from ..variants import shard_config, shard_ranges, solve_sources, variant_configs
from .environment import Log, stamp, write_csv

__all__ = ["run_perturbations", "perturbations_for", "perturbed_problem", "run_shard", "run_certify",
           "certify_provenance", "run_merge",
           "solve_landing"]


def run_perturbations(out_csv: str | os.PathLike, *, n: int, seed: int, sd_deg: Mapping[str, float],
                      log: Log = stamp) -> None:
    """All perturbations of the study (deg), one independent random stream per global landing
    index (``skiacl.study.perturbations``), as CSV (``index``, ``eps_<posture>``; full precision)."""
    table = perturbation_table(int(seed), int(n), dict(sd_deg))
    write_csv(table, out_csv)
    log(f"wrote {n} perturbations (seed {seed}, SD {dict(sd_deg)} deg) to {out_csv}")


def perturbations_for(csv: str | os.PathLike, start: int, stop: int, seed: int, sd_deg: Mapping) -> "Any":
    """Rows [start, stop) of the perturbation table, checked against a fresh draw."""
    table = pd.read_csv(csv, float_precision="round_trip")
    rows = table[(table["index"] >= start) & (table["index"] < stop)].sort_values("index")
    if rows["index"].tolist() != list(range(start, stop)):
        raise ValueError(f"{csv}: does not hold the landing indices [{start}, {stop})")
    eps = rows[[f"eps_{p}" for p in POSTURE]].to_numpy(float)
    fresh = draw_perturbations(int(seed), stop - start, dict(sd_deg), start=start)
    if not np.array_equal(eps, fresh):
        raise ValueError(f"{csv}: perturbations of [{start}, {stop}) differ from the draw of seed {seed} "
                         f"with SD {dict(sd_deg)}: the table is stale")
    return eps


def perturbed_problem(cfg: Mapping, reference_h5: str | os.PathLike, *, print_level: int | None = None,
                      log: Log = stamp):
    """OP_per of a study (``cfg`` is :func:`skiacl.variants.shard_config`) around its reference,
    built as every shard job builds it (also used by :func:`solve_landing`); ``print_level``
    overrides IPOPT's."""
    settings = OcpSettings.from_dict(cfg["ocp"])
    if print_level is not None:  # in every option set OP_per merges (ipopt_warm comes last)
        for name in ("ipopt_per", "ipopt_warm"):
            setattr(settings, name, {**getattr(settings, name), "print_level": int(print_level)})
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    return PerturbedProblem(model, load_reference(reference_h5), settings, log=log)


def run_shard(out_h5: str | os.PathLike, reference_h5: str | os.PathLike, perturbations_csv: str | os.PathLike,
              cfg: Mapping, *, start: int, stop: int, extra_provenance: Mapping | None = None,
              checkpoint_dir: str | os.PathLike | None = None, log: Log = stamp) -> int:
    """Solve OP_per for the landings [start, stop): OP_per is built once for the reference, then
    each landing is solved from its perturbation; a failed solve is stored with its status. Writes
    one HDF5 shard (``skiacl.study.store.write_shard``, atomic). ``cfg`` is
    :func:`skiacl.variants.shard_config`. The audited landings (``study.audit``) are also solved
    from the audit's starts, into their attempts. Certification is the next job's
    (:func:`run_certify`).

    With ``checkpoint_dir`` every landing is stored as soon as it is solved, as a one-landing
    shard ``landing_<i>.h5`` there (atomic), and the shard is their merge
    (:func:`skiacl.study.store.merge_shards`); the directory is removed after. A job that was
    interrupted (a crash, a killed session, a preempted cluster job) and is run again solves only
    the landings without a checkpoint of the same provenance (:func:`_checkpointed`). Each
    landing's solve depends only on its own perturbation and the reference, so a resumed shard
    holds the same landings as one run straight through (tested). Returns the number of landings
    solved here (not resumed)."""
    start, stop = int(start), int(stop)
    study = cfg["study"]
    eps = perturbations_for(perturbations_csv, start, stop, study["seed"], study["sd_deg"])
    extra = {"kind_of_run": "OP_per shard", "root_seed": int(study["seed"]), "index_start": start,
             "index_stop": stop, "model_hash": cfg["model_hash"], "reference_sha256": sha256_file(reference_h5),
             **software_versions(), **dict(extra_provenance or {})}
    prov = provenance(cfg, extra=extra, timestamp=False)
    cp = Path(checkpoint_dir) if checkpoint_dir is not None else None
    done = _checkpointed(cp, prov, start, stop, log) if cp is not None else {}
    todo = [i for i in range(start, stop) if i not in done]
    results, n = [], stop - start
    if todo:
        t0 = time.perf_counter()
        problem = perturbed_problem(cfg, reference_h5, log=log)
        log(f"OP_per built in {time.perf_counter() - t0:.1f} s; solving landings [{start}, {stop})"
            + (f", {len(done)} of them resumed from {cp}" if done else ""))
        audited, auditor = _audit_plan(cfg, problem, start, stop, log)
    for k, i in enumerate(range(start, stop)):
        if i in done:
            log(f"landing {k + 1} of {n} (global index {i}): resumed from its checkpoint {done[i]} "
                "(solved by an earlier, interrupted run of this job)")
            continue
        res = problem.solve(eps[k], index=i)
        rec = res.record
        if i in audited:  # the classification-stability audit: independent starts, in the attempts
            rec.attempts = list(rec.attempts) + auditor.entries(auditor.solve_results(eps[k], index=i), index=i)
        rf, fin = res.refinement, res.final
        mesh_note = ""
        if rf is not None:
            how = ("converged within the tolerance" if rf.converged else
                   f"class settled by level {rf.envelope_level}'s envelope" if rf.envelope_level >= 0 else
                   "NOT converged within the tolerance")
            mesh_note = (f" after {rf.final_level} refinement level(s), {res.iterations} iterations in all, "
                         f"{how}, error {rf.peak_error[0]:.0f}/{rf.peak_error[1]:.0f} N")
        log(f"landing {k + 1} of {n} (global index {i}): {rec.status} ({rec.return_status}), "
            f"{rec.iterations} iterations, {rec.wall_seconds:.1f} s; peak ACL R {fin.analysis.peak_acl[0]:.0f} N, "
            f"L {fin.analysis.peak_acl[1]:.0f} N{mesh_note}; attempts {';'.join(rec.attempts)}")
        if cp is not None:
            write_shard(_checkpoint_path(cp, i), [res], {**prov, "index_start": i, "index_stop": i + 1},
                        index_range=(i, i + 1))
        else:
            results.append(res)
    if cp is None:
        write_shard(out_h5, results, prov, index_range=(start, stop))
    else:
        merge_shards([_checkpoint_path(cp, i) for i in range(start, stop)], out_h5,
                     expected_config_hash=prov["config_hash"], expected_range=(start, stop),
                     strict_keys=_CHECKPOINT_MATCH)
        shutil.rmtree(cp)
    ok = int(read_landings(out_h5)["status"].isin(OK_STATUS).sum())
    log(f"wrote {out_h5}: {ok} of {n} landings converged or acceptable"
        + (f" ({len(done)} resumed from checkpoints)" if done else ""))
    return len(todo)


#: provenance keys a landing checkpoint must share with its shard job to be reused (and that the
#: merge of the checkpoints into the shard requires to agree)
_CHECKPOINT_MATCH = ("config_hash", "reference_sha256", "root_seed")


def _checkpoint_path(cp: Path, i: int) -> Path:
    """The checkpoint file of global landing ``i`` in directory ``cp``."""
    return cp / f"landing_{int(i)}.h5"


def _checkpointed(cp: Path, prov: Mapping, start: int, stop: int, log: Log) -> dict:
    """{i: path} of the landings of [start, stop) with a checkpoint in ``cp`` that this job can
    reuse: its content checksum holds, and its config hash, reference checksum and seed are the
    job's, and it holds landing i alone. Any other file is named in the log and solved again."""
    out: dict = {}
    if not cp.is_dir():
        return out
    for i in range(start, stop):
        p = _checkpoint_path(cp, i)
        if not p.exists():
            continue
        try:
            verify_content(p)
            got = read_provenance(p)
            same = all(got.get(k) == prov[k] for k in _CHECKPOINT_MATCH) and \
                (int(got["index_start"]), int(got["index_stop"])) == (i, i + 1)
        except Exception as exc:  # unreadable: solved again, never trusted
            log(f"checkpoint {p} is not usable ({type(exc).__name__}: {exc}); landing {i} is solved again")
            continue
        if same:
            out[i] = p
        else:
            log(f"checkpoint {p} belongs to another configuration or reference; landing {i} is solved again")
    return out


def _audit_plan(cfg: Mapping, problem, start: int, stop: int, log: Log) -> tuple[set, Any]:
    """The audited landings of [start, stop) (``study.audit``, :func:`skiacl.study.audit.audit_sample`)
    and one solver of the audit's starts (None when none is audited here)."""
    study = cfg["study"]
    a = study.get("audit") or {}
    sample = audit_sample(study["seed"], study["n"], a.get("fraction", 0.0), a.get("min_landings", 0))
    mine = {i for i in sample if start <= i < stop}
    if not mine:
        return set(), None
    starts = list(a.get("starts", []))
    log(f"classification-stability audit: landings {sorted(mine)} of this shard, starts {starts}")
    return mine, Auditor(problem.model, problem.ref, problem.s, starts, base=problem.base, log=log)


def run_certify(shard_h5: str | os.PathLike, out_h5: str | os.PathLike, reference_h5: str | os.PathLike,
                perturbations_csv: str | os.PathLike, cfg: Mapping, certify: Mapping, *,
                extra_provenance: Mapping | None = None, checkpoint: str | os.PathLike | None = None,
                log: Log = stamp) -> dict:
    """Certify the landings of one shard (:mod:`skiacl.ocp.certify`): those whose deciding peak
    is in ``certify['band']`` x ``certify['threshold']`` (or, with ``uncertain``, whose class could
    flip within their mesh error) are solved again from ``certify['starts']`` and the lowest-J2
    solution is stored; every other landing is copied unchanged. ``cfg`` is the shard's
    :func:`skiacl.variants.shard_config` (it builds OP_per, only when some landing is certified),
    ``certify`` :func:`skiacl.variants.certify_config`'s ``certify``. Writes ``out_h5`` (atomic,
    the shard's layout and provenance plus ``certify_*`` keys: the certification's config, hash,
    versions and commit, the certified indices, its wall seconds and ``extra_provenance``).

    With ``checkpoint`` (a file path) the shard with the landings certified so far is kept there
    (atomic, rewritten after each certified landing), so that a job that was interrupted and is
    run again certifies only the landings it had not finished; the file is removed at the end. A
    checkpoint is used only if its checksum holds and it was made from this shard (its content
    checksum) by this certification (its ``certify_config_hash``). Each landing's certification
    depends only on its own stored solution and perturbation, so a resumed job writes the same
    landings as one run straight through (tested).
    Returns {index: Choice} of the certified landings."""
    thr, band, unc = float(certify["threshold"]), list(certify["band"]), bool(certify["uncertain"])
    tie_err, failed = bool(certify["tie_mesh_error"]), bool(certify["failed"])
    envelopes = (RefinementSettings.from_dict(cfg["ocp"].get("refinement")).envelopes()
                 if bool(certify["screen"]) else None)
    prov_in = read_provenance(shard_h5)
    if prov_in.get("config_hash") != config_hash(cfg):
        raise ValueError(f"{shard_h5}: config_hash {prov_in.get('config_hash')} is not that of this study's solves "
                         f"({config_hash(cfg)}): the shard belongs to another configuration")
    df = read_landings(shard_h5)
    done = df["index"][df["certified"] | df["attempts"].str.contains("certified:", regex=False)].tolist()
    if done:
        raise ValueError(f"{shard_h5}: landings {done[:10]} are certified already (a shard written by skiacl "
                         "0.7.0, whose shard job certified): a shard is certified once")
    branches = [Branch.from_row(row) for row in df.to_dict("records")]
    todo = [b for b in branches if needs_certification(b, thr, band, unc, failed=failed)]
    n_failed = sum(1 for b in todo if not b.ok)
    log(f"certification of {shard_h5}: {len(todo)} of {len(branches)} landings have their deciding peak in "
        f"{band} x {thr:g} N{' or are numerically uncertain' if unc else ''}"
        f"{f' or failed ({n_failed})' if n_failed else ''}; starts {list(certify['starts'])}"
        f"{'; a start stops refining once it cannot reach the branch J2' if envelopes is not None else ''}")
    extra = certify_provenance(certify)
    source = content_hash(shard_h5)
    cp = Path(checkpoint) if checkpoint is not None else None
    choices = _certify_checkpoint(cp, extra["certify_config_hash"], source, log) if cp is not None else {}
    current = cp if choices else Path(shard_h5)  # the shard with the landings certified so far
    replace, update = [], {}
    t_all = time.perf_counter()
    rest = [b for b in todo if b.index not in choices]
    if rest:
        study = cfg["study"]
        lo, hi = int(df["index"].min()), int(df["index"].max()) + 1
        eps = perturbations_for(perturbations_csv, lo, hi, study["seed"], study["sd_deg"])
        problem = perturbed_problem(cfg, reference_h5, log=log)
        auditor = Auditor(problem.model, problem.ref, problem.s, list(certify["starts"]), base=problem.base, log=log)
    for k, b in enumerate(todo):
        if b.index in choices:
            log(f"landing {k + 1} of {len(todo)} certified (global index {b.index}): resumed from the checkpoint "
                f"{cp} ({choices[b.index].chosen} reported)")
            continue
        t0 = time.perf_counter()
        # the starts are refined to the end (never by the band rule: their J2 are compared),
        # except that a start stops once it cannot reach the branch's J2 (j2_screen)
        screen = j2_screen(b, envelopes) if b.ok else None
        solved = auditor.solve_results(eps[b.index - lo], index=b.index, settle=screen or False)
        c = certify_one(b, solved, thr, mesh_error=tie_err)
        if not b.ok and c.winner is None:  # no start solved it either: say why, from its solves
            c.attempts.append(_failure_entry(problem, eps[b.index - lo], solved))
        choices[b.index] = c.choice
        rep, upd = [], {}
        if c.winner is None:
            upd[b.index] = {"attempts": c.attempts, "iterations": c.iterations, "wall_seconds": c.wall_seconds,
                            "certified": 1, "certify_tie": int(bool(c.choice.tie))}
        else:
            rep.append(certified_landing(c, b, eps[b.index - lo]))
        if cp is not None:
            rewrite_shard(current, cp, replace=rep, update=upd,
                          provenance={"certify_checkpoint_source": source,
                                      "certify_checkpoint_config_hash": extra["certify_config_hash"],
                                      "certify_checkpoint_choices": _choices_json(choices)})
            current = cp
        else:
            replace += rep
            update.update(upd)
        sols = "; ".join(e for e in c.attempts if e.startswith("certify_"))
        log(f"landing {k + 1} of {len(todo)} certified (global index {b.index}): {c.choice.chosen} reported"
            f"{f', tie {c.choice.tie}' if c.choice.tie else ''}; {time.perf_counter() - t0:.1f} s; {sols}")
    extra.update({"certify_n": len(todo), "certify_indices": [b.index for b in todo],
                  "certify_wall_seconds": round(time.perf_counter() - t_all, 3)})
    extra.update({(k if k.startswith("certify_") else f"certify_{k}"): v for k, v in (extra_provenance or {}).items()})
    rewrite_shard(current, out_h5, replace=replace, update=update, provenance=extra, drop_provenance=_CHECKPOINT_KEYS)
    if cp is not None and cp.exists():
        cp.unlink()
    n_rep = sum(1 for c in choices.values() if c.chosen != "branch")
    log(f"wrote {out_h5}: {len(todo)} certified, {n_rep} by another start's solution")
    return choices


def _failure_entry(problem, eps_deg, solved: Mapping) -> str:
    """The ``failure:<cause>:<why>`` attempts entry of a landing no start solved
    (:func:`skiacl.ocp.diagnose.diagnose_failure` on the first start's failed iterate)."""
    m = problem.model
    q1 = np.array(problem.X_ref[:m.nq, 0], float)
    q1[problem.posture_idx] += np.radians(np.asarray(eps_deg, float))
    first = next(iter(solved.values()), None)
    if first is None:
        return "failure:solver:no start was solved"
    rec = first.record
    d = diagnose_failure(m, problem.mesh, q1, rec.X, rec.U, {n: r.final.status for n, r in solved.items()})
    return f"failure:{d['cause']}:{d['why']}".replace(";", ",")


_CHECKPOINT_KEYS = ("certify_checkpoint_source", "certify_checkpoint_config_hash", "certify_checkpoint_choices")


def _choices_json(choices: Mapping) -> str:
    """The certification choices so far as JSON ({index: [chosen, tie]}), kept in a checkpoint."""
    return json.dumps({str(i): [c.chosen, list(c.tie)] for i, c in sorted(choices.items())})


def _certify_checkpoint(cp: Path, certify_hash: str, source: str, log: Log) -> dict:
    """{index: Choice} of the landings certified in the checkpoint ``cp`` when it can be reused
    (its checksum holds, it was made from the shard of content checksum ``source`` by the
    certification of hash ``certify_hash``); {} when there is none or it cannot be used (logged)."""
    if not cp.exists():
        return {}
    try:
        verify_content(cp)
        p = read_provenance(cp)
        if p.get("certify_checkpoint_source") != source or p.get("certify_checkpoint_config_hash") != certify_hash:
            log(f"checkpoint {cp} was made from another shard or certification: certifying from the start")
            return {}
        return {int(i): Choice(c, list(t)) for i, (c, t) in json.loads(p["certify_checkpoint_choices"]).items()}
    except Exception as exc:  # unreadable: never trusted
        log(f"checkpoint {cp} is not usable ({type(exc).__name__}: {exc}): certifying from the start")
        return {}


def certify_provenance(certify: Mapping) -> dict:
    """The ``certify_*`` provenance keys a certified shard carries for the certification
    ``certify`` (``study.certify`` with the threshold, as :func:`run_certify` takes it); its
    ``certify_config_hash`` is what the merge and ``skiacl progress`` check."""
    return {f"certify_{k}": v for k, v in provenance(dict(certify), timestamp=False).items()}


def run_merge(shards: Sequence[str | os.PathLike], out_h5: str | os.PathLike, *, expected_config_hash: str,
              n: int, log: Log = stamp) -> None:
    """Merge the shards of a study into one results file (``merge_shards``: config hash, index
    ranges, mesh and layout checked; certified shards must agree on their certification,
    ``certify_config_hash``)."""
    merge_shards(list(shards), out_h5, expected_config_hash=expected_config_hash, expected_range=(0, int(n)),
                 strict_keys=("config_hash", "root_seed", "certify_config_hash"))
    log(f"merged {len(shards)} shard(s), {n} landings, into {out_h5}; content sha256 {content_hash(out_h5)}")


def solve_landing(config: Mapping, index: int, *, variant: str = "base", results: str | os.PathLike = "results",
                  print_level: int = 5, log: Log = stamp) -> tuple[Any, dict | None, dict]:
    """Solve OP_per again for landing ``index`` of a finished (or partly run) study, for
    debugging, with IPOPT's ``print_level`` (5: the full iteration log on stdout). Nothing is
    written. ``config`` is the validated workflow config (e.g.
    :func:`skiacl.config.load_workflow_config`), ``results`` the workflow's results directory.

    Uses exactly what the shard job used: the variant's ``reference.h5`` (refused if it was
    solved for another configuration), its perturbation (``perturbations.csv`` when present,
    checked against a fresh draw of ``SeedSequence(seed, spawn_key=(index,))``) and the same ocp
    settings. Returns the ``LandingResult``, the stored row of the landing's shard (the study
    path's solution; or of ``landings.h5`` when the shard is gone) as a dict (``None`` if not
    solved yet) and a dict of the paths used."""
    variants = variant_configs(config)
    if variant not in variants:
        raise ValueError(f"no study variant {variant!r} (the config has {', '.join(variants)})")
    src = solve_sources(variants, variant, version=__version__)
    cfg = shard_config(variants[variant], src["model_hash"], __version__)
    n, seed, sd = int(cfg["study"]["n"]), int(cfg["study"]["seed"]), cfg["study"]["sd_deg"]
    index = int(index)
    if not 0 <= index < n:
        raise ValueError(f"landing index {index} is outside the study's range 0..{n - 1} (study.n = {n})")
    ref_src, sol_src = src["reference"], src["solves"]
    root = Path(results)
    ref_h5 = root / ref_src / "reference.h5"
    if not ref_h5.is_file():
        raise ValueError(f"{ref_h5}: no reference solution; run the workflow first (its reference rule)")
    with h5py.File(ref_h5, "r") as f:
        ref_hash = f.attrs.get("config_hash")
    if ref_hash != src["reference_hash"]:
        raise ValueError(f"{ref_h5} was solved for another configuration (config_hash {ref_hash}, this config "
                         f"has {src['reference_hash']}): rerun the workflow with this config first")
    csv = root / variant / "perturbations.csv"
    if csv.is_file():
        eps = perturbations_for(csv, index, index + 1, seed, sd)[0]
    else:
        eps = perturbation(seed, index, sd)
    stored, stored_from = None, None
    k = next((j for j, (a, b) in enumerate(shard_ranges(n, variants[sol_src]["study"]["shard_size"]))
              if a <= index < b), None)
    # the shard first: it holds the study path's solution, which this solve repeats (landings.h5
    # holds the certified one, possibly from another start)
    for cand in (root / sol_src / "shards" / f"shard_{k}.h5", root / sol_src / "landings.h5"):
        if cand.is_file():
            df = read_landings(cand)
            rows = df[df["index"] == index]
            if len(rows):
                stored, stored_from = rows.iloc[0].to_dict(), cand
                break
    log(f"landing {index} of variant {variant!r}: reference {ref_h5}, perturbation (deg) "
        + ", ".join(f"{p} {v:.4g}" for p, v in zip(POSTURE, eps)))
    problem = perturbed_problem(cfg, ref_h5, print_level=print_level, log=log)
    log(f"solving landing {index} (IPOPT print_level {int(print_level)})")
    sys.stdout.flush()
    res = problem.solve(np.asarray(eps, float), index=index)
    sys.stdout.flush()
    return res, stored, {"reference": str(ref_h5), "perturbations": str(csv) if csv.is_file() else None,
                         "stored": str(stored_from) if stored_from else None}
