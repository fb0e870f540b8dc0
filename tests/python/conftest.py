"""Shared test support of tests/python.

``@pytest.mark.needs_build(path, target)``: the test needs a file that ``make <target>``
builds (``make test-python`` builds them all first).  A missing file makes the test
fail with a message naming the target, instead of skipping it: a suite that skips what
it was meant to test would pass without testing anything.

``mcast_addr``: a multicast group and UDP port of the test's own, for a virtual ECU on
python-can's udp_multicast bus (random, so that runs on one host do not mix); on a host without
an IPv4 multicast route the test fails, saying so (multicast is a facility the suites need).

The skip policy (tests/skip_policy.py, docs/testing.md): a run that skipped anything outside its
allow-list fails.
"""

from __future__ import annotations

import random
import socket
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from skip_policy import pytest_runtest_logreport, pytest_sessionfinish  # noqa: E402, F401  (hooks)


def pytest_configure(config):
    config.addinivalue_line("markers", "needs_build(path, target): fails (not skips) the test when path, "
                                       "which `make target` builds, is missing")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("needs_build"):
        path, target = mark.args
        if not Path(path).exists():
            pytest.fail(f"{path} is missing: run `make {target}` (`make test-python` builds it first)",
                        pytrace=False)


def multicast_ok() -> bool:
    """True when this host can join an IPv4 multicast group (a route for 224.0.0.0/4)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                         socket.inet_aton("239.74.163.2") + socket.inet_aton("0.0.0.0"))
        return True
    except OSError:
        return False


@pytest.fixture
def mcast_addr() -> tuple[str, int]:
    if not multicast_ok():
        pytest.fail("IPv4 multicast is not available on this host (no route for 224.0.0.0/4): the virtual "
                    "ECU tests need it; add one, e.g. `ip route add 224.0.0.0/4 dev lo`", pytrace=False)
    return f"239.75.{random.randint(2, 250)}.{random.randint(2, 250)}", random.randint(40000, 60000)
