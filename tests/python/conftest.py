"""Shared test support of tests/python.

``@pytest.mark.needs_build(path, target)``: the test needs a file that ``make <target>``
builds (``make test-python`` builds them all first).  A missing file makes the test
fail with a message naming the target, instead of skipping it: a suite that skips what
it was meant to test would pass without testing anything.
"""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_configure(config):
    config.addinivalue_line("markers", "needs_build(path, target): fails (not skips) the test when path, "
                                       "which `make target` builds, is missing")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("needs_build"):
        path, target = mark.args
        if not Path(path).exists():
            pytest.fail(f"{path} is missing: run `make {target}` (`make test-python` builds it first)",
                        pytrace=False)
