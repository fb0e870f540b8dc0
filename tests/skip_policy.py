"""The skip policy of the pytest suites (docs/testing.md, "Skips"): a skip where a failure
belongs would let a suite pass without testing what it is for, so a run that skipped anything
outside ALLOWED_SKIPS fails, naming each skip and its reason. A missing pinned dependency, a
missing build product or a facility the suites need (IPv4 multicast) is a failure of the test
itself, with what is missing, never a skip.

tests/python/conftest.py and tests/vcan/conftest.py import the two hooks below.
"""

from __future__ import annotations

import pytest

# (directory of the test file relative to the root, a substring of the skip's reason): the skips
# that are allowed. Each one is listed, with why, in docs/testing.md.
ALLOWED_SKIPS: tuple[tuple[str, str], ...] = (
    # tests/vcan outside the VM of `make test-vcan` (real SocketCAN): only when pytest is run on
    # tests/vcan by hand; inside the harness (ASSG_VCAN=1) nothing is skipped
    ("tests/vcan", "real SocketCAN: these tests run inside the VM of `make test-vcan`"),
)

_pending: list[tuple[str, str]] = []  # (node id, reason) of each skip of this pytest process


def _allowed(nodeid: str, reason: str) -> bool:
    return any(nodeid.startswith(d + "/") and text in reason for d, text in ALLOWED_SKIPS)


def pytest_runtest_logreport(report):
    if not report.skipped or hasattr(report, "wasxfail"):
        return
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    _pending.append((report.nodeid, reason.removeprefix("Skipped: ")))


def pytest_sessionfinish(session, exitstatus):
    bad = [(n, r) for n, r in _pending if not _allowed(n, r)]
    if not bad:
        return
    tr = session.config.pluginmanager.get_plugin("terminalreporter")
    lines = ["", f"SKIP POLICY: {len(bad)} test(s) skipped outside the allow-list "
                 "(tests/skip_policy.py, docs/testing.md): a skip where a failure belongs"]
    lines += [f"  {n}: {r}" for n, r in bad]
    text = "\n".join(lines)
    if tr is not None:
        tr.write_line(text, red=True, bold=True)
    else:
        print(text)
    if session.exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
