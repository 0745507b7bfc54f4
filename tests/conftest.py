"""Test-suite policy shared by every test.

With ``CI=true`` in the environment (``.ci/run`` sets it) a skipped test fails: the
tests skip only when a tool they need (Yosys, Verilator, Icarus, g++) is missing, and
in CI every tool must be there, so that no check silently stops running.
"""

from __future__ import annotations

import os

import pytest

IN_CI = os.environ.get("CI", "").lower() == "true"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if IN_CI and report.skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped in CI (CI=true), where every tool must be installed: {reason}"
