"""Test-suite policy shared by every test.

With ``CI=true`` in the environment (``.ci/run`` sets it) a skipped test fails: the
tests skip only when a tool they need (Yosys, Verilator, Icarus, g++) is missing, and
in CI every tool must be there, so that no check silently stops running.

The caches the tests build into (Verilator models, the cocotb build, exported Verilog)
live outside the source tree: ``RIDGEFLOW_CACHE_DIR`` (:mod:`ridgeflow.sim.harness.cache_dir`)
is set here, unless it is already set, to ``$XDG_CACHE_HOME/ridgeflow`` (default
``~/.cache/ridgeflow``), or to ``ridgeflow-cache-<uid>`` in the temporary directory when
that cannot be created.  Every process of a run (pytest-xdist workers included) gets the
same folder, and runs reuse it: each model is built once, under a file lock, by whichever
worker needs it first.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from ridgeflow.sim.harness.cache_dir import CACHE_ENV

IN_CI = os.environ.get("CI", "").lower() == "true"


def _test_cache_root() -> str:
    """The cache root of the test suite (see the module docstring)."""
    xdg = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    for root in (Path(xdg) / "ridgeflow",
                 Path(tempfile.gettempdir()) / f"ridgeflow-cache-{os.getuid()}"):
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(root, os.W_OK):
            return str(root)
    raise RuntimeError(f"no writable cache folder for the tests: set {CACHE_ENV}")


CACHE_FROM_USER = bool(os.environ.get(CACHE_ENV))
if not CACHE_FROM_USER:
    os.environ[CACHE_ENV] = _test_cache_root()


@pytest.fixture
def cache_from_user():
    """Whether ``RIDGEFLOW_CACHE_DIR`` came from the environment (not from this file)."""
    return CACHE_FROM_USER


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if IN_CI and report.skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped in CI (CI=true), where every tool must be installed: {reason}"
