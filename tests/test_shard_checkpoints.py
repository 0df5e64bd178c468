"""Landing checkpoints of the shard job (skiacl.jobs.montecarlo.run_shard with checkpoint_dir):
an interrupted job, run again, solves only the landings it has not stored, and its shard holds
the same landings as one run straight through. The OP_per solves are replaced by fake results
(tests/study_fakes.py), which depend only on the landing index, as a real landing's solve depends
only on its perturbation and the reference."""
from __future__ import annotations

import pytest

from skiacl.jobs import montecarlo
from skiacl.study.store import content_hash, read_landings, read_provenance
from study_fakes import fake_refined

START, STOP = 4, 9
CFG = {"study": {"seed": 7, "n": 12, "sd_deg": {p: 5.0 for p in ("trunk", "hip_r", "knee_r", "ankle_r", "hip_l",
                                                                  "knee_l", "ankle_l")}, "audit": {}},
       "model_hash": "m", "ocp": {}}


class FakeProblem:
    """Stands in for PerturbedProblem: landing i's result is fake_refined(i) (refinement meshes of
    different sizes per landing); ``fail_at`` raises at that landing, as a killed job stops."""

    def __init__(self, fail_at: int | None = None):
        self.solved: list[int] = []
        self.fail_at = fail_at

    def solve(self, eps, index):
        if index == self.fail_at:
            raise KeyboardInterrupt("the session ended")
        self.solved.append(index)
        return fake_refined(index, n_fine=12 + index % 3)


@pytest.fixture
def job(tmp_path, monkeypatch):
    """The inputs of one shard job and a way to run it with a given fake problem."""
    csv, ref = tmp_path / "perturbations.csv", tmp_path / "reference.h5"
    montecarlo.run_perturbations(csv, n=CFG["study"]["n"], seed=CFG["study"]["seed"], sd_deg=CFG["study"]["sd_deg"],
                                 log=lambda m: None)
    ref.write_bytes(b"a reference")

    def run(problem, out, cp, log=None, cfg=CFG):
        monkeypatch.setattr(montecarlo, "perturbed_problem", lambda *a, **k: problem)
        return montecarlo.run_shard(out, ref, csv, cfg, start=START, stop=STOP, checkpoint_dir=cp,
                                    log=log or (lambda m: None))
    return run


def test_an_interrupted_shard_resumes_and_equals_one_run_straight_through(job, tmp_path):
    straight = tmp_path / "straight.h5"
    assert job(FakeProblem(), straight, None) == STOP - START  # the old path: no checkpoints
    out, cp = tmp_path / "shards" / "shard_1.h5", tmp_path / "shards" / "shard_1.partial"
    out.parent.mkdir()
    with pytest.raises(KeyboardInterrupt):
        job(FakeProblem(fail_at=7), out, cp)
    assert not out.exists() and sorted(p.name for p in cp.iterdir()) == ["landing_4.h5", "landing_5.h5", "landing_6.h5"]
    lines: list[str] = []
    again = FakeProblem()
    assert job(again, out, cp, lines.append) == 2
    assert again.solved == [7, 8]  # only what was missing
    assert sum("resumed from its checkpoint" in m for m in lines) == 3
    assert not cp.exists()  # removed once the shard is written
    # the same landings, trajectories and refined meshes as the run straight through
    assert content_hash(out) == content_hash(straight)
    assert read_landings(out)["index"].tolist() == list(range(START, STOP))
    prov, prov0 = read_provenance(out), read_provenance(straight)
    assert (prov["index_start"], prov["index_stop"]) == (START, STOP)
    for k in ("config_hash", "reference_sha256", "root_seed", "model_hash"):
        assert prov[k] == prov0[k]


def test_a_checkpoint_of_another_configuration_is_solved_again(job, tmp_path):
    out, cp = tmp_path / "shard.h5", tmp_path / "shard.partial"
    with pytest.raises(KeyboardInterrupt):
        job(FakeProblem(fail_at=6), out, cp)
    other = {**CFG, "study": {**CFG["study"], "seed": 8}}  # another study: its config hash differs
    montecarlo.run_perturbations(tmp_path / "perturbations.csv", n=12, seed=8, sd_deg=CFG["study"]["sd_deg"],
                                 log=lambda m: None)
    lines: list[str] = []
    again = FakeProblem()
    job(again, out, cp, lines.append, cfg=other)
    assert again.solved == list(range(START, STOP))
    assert sum("belongs to another configuration" in m for m in lines) == 2
    assert read_provenance(out)["root_seed"] == 8


def test_a_corrupt_checkpoint_is_never_trusted(job, tmp_path):
    out, cp = tmp_path / "shard.h5", tmp_path / "shard.partial"
    with pytest.raises(KeyboardInterrupt):
        job(FakeProblem(fail_at=6), out, cp)
    (cp / "landing_5.h5").write_bytes(b"not an HDF5 file")
    lines: list[str] = []
    again = FakeProblem()
    job(again, out, cp, lines.append)
    assert again.solved == [5, 6, 7, 8]
    assert any("landing_5.h5 is not usable" in m for m in lines)
