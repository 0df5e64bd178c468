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
