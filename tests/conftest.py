"""Fixtures shared by several test modules."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def tiny_study(tmp_path_factory) -> Path:
    """The tiny study (config/test.yaml) run once per test session through the real ``snakemake``
    CLI in a temporary copy of the workflow (tests/test_workflow_e2e.py, tests/test_reliability.py).
    Do not modify it: copy it first (``test_workflow_e2e.copy_study``)."""
    from test_workflow_e2e import CONFIG, copy_tree, run
    tree = copy_tree(tmp_path_factory.mktemp("study"))
    run(tree, "--configfile", CONFIG, label="tiny study, full run")
    return tree


def pytest_configure(config):
    """One library cache for compiled interval derivatives per test session (a fresh one: the
    first build compiles, as on a new machine); subprocesses (snakemake) inherit it."""
    import os
    import tempfile
    os.environ.setdefault("SKIACL_CACHE", tempfile.mkdtemp(prefix="skiacl-cache-"))


#: The CI-sized mesh of the solver tests: 20 ms over touchdown - 0.12 s .. touchdown + 0.06 s
#: (OP_ref 9 intervals, OP_per 8 intervals, 866 variables); each solve takes about a second.
COARSE = {"mesh_step": 0.02, "mesh_fine_step": None, "reference_before_touchdown": 0.12,
          "reference_after_touchdown": 0.06, "ipopt": {"mu_init": 1e-3, "max_iter": 1500},
          # one OP_ref solve per session: t1 alignment and OP_ref's refinement are tested on the
          # tiny study's reference (tests/test_reference_refinement.py)
          "t1_alignment": "nearest_node",
          # the solver tests exercise the warm start from OP_per(0) (its duals, the continuation,
          # the audit's kinematic start); the default branch from OP_ref's trajectory is the tiny
          # study's (config/test.yaml, tests/test_workflow_e2e.py) and tests/test_ocp_audit.py's
          "warm_start_from": "op_per_0"}


@pytest.fixture(scope="session")
def coarse_reference(tmp_path_factory):
    """(model, reference): OP_ref, OP_per(0) and its sensitivity on the :data:`COARSE` mesh, as
    the reference rule computes them, read back through the reference file. Shared by the solver
    tests (one OP_ref solve per session); do not modify it."""
    from skiacl.config import REPO_ROOT
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData, solve_study_reference
    from skiacl.ocp.io import load_reference, save_reference
    model = SkierModel.from_config(None)
    data = TrackingData.from_recording(load_recording(REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv"))
    ref = solve_study_reference(model, data, OcpSettings.from_dict(COARSE), log=lambda _m: None)
    assert ref.base is not None and ref.base.sensitivity is not None, ref.base_failure
    path = tmp_path_factory.mktemp("coarse_reference") / "reference.h5"
    save_reference(path, ref, {"config_hash": "test"})
    return model, load_reference(path)


class Numerics:
    """Records the quantities that solver-dependent tests assert on (``numerics`` marker), so
    bench/numerics_spread.py can measure their spread across floating-point environments. Writes
    one JSON line per value to $SKIACL_NUMERICS_RECORD when it is set; otherwise does nothing."""

    def __init__(self, test_id: str):
        import os
        self.test_id = test_id
        self.path = os.environ.get("SKIACL_NUMERICS_RECORD")

    def record(self, key: str, value, bound=None, kind: str = "le") -> None:
        """``value`` of quantity ``key``; ``bound`` the test's tolerance and ``kind`` how it is
        applied ("le": value <= bound, "ge": value >= bound, "eq": an exact property)."""
        if not self.path:
            return
        import json
        line = {"test": self.test_id, "key": key, "value": _plain(value), "bound": _plain(bound), "kind": kind}
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(line) + "\n")


def _plain(v):
    import numpy as np
    if v is None or isinstance(v, (bool, str)):
        return v
    a = np.asarray(v, dtype=float)
    return float(a) if a.ndim == 0 else a.tolist()


@pytest.fixture
def numerics(request) -> Numerics:
    """See :class:`Numerics`."""
    return Numerics(request.node.nodeid)


#: Fixtures that solve OP_ref or run the workflow: a test that uses one is slow.
SOLVING_FIXTURES = {"coarse_reference", "tiny_study", "twin"}


def pytest_collection_modifyitems(config, items):
    """Mark as ``slow`` every test that solves (a ``numerics`` test, or one that uses a solving
    fixture), so ``pytest -m "not slow"`` is the quick edit-test subset."""
    for item in items:
        if item.get_closest_marker("numerics") or SOLVING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
