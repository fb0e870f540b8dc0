"""Tests on a real SocketCAN interface (vcan0), run by `make test-vcan`.

scripts/vcan_vm.py boots a stock Debian kernel with virtme-ng (this host's kernel
has no CAN), creates vcan0 and runs `python -m pytest tests/vcan` inside the VM
with ASSG_VCAN=1; on a host that has vcan it runs them natively.  Outside that
harness every test here is skipped: the one skip the skip policy allows (tests/skip_policy.py,
docs/testing.md); inside it, a skip fails the run.

The environment the harness sets:
  ASSG_VCAN=1          we are on a machine with a SocketCAN interface to test on
  ASSG_VCAN_IFACE      its name (vcan0)
  ASSG_VCAN_OUT        a directory that survives the VM (logs, candump files): the
                       host prints what the tests leave there

Fixtures for the tests: iface, out_dir, bins (paths of the built programs),
bg (starts a background process, stopped at teardown), socketcan_bus.
"""
from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from skip_policy import pytest_runtest_logreport, pytest_sessionfinish  # noqa: E402, F401  (hooks)
IN_HARNESS = os.environ.get("ASSG_VCAN") == "1"


def pytest_collection_modifyitems(config, items):
    if IN_HARNESS:
        return
    skip = pytest.mark.skip(reason="real SocketCAN: these tests run inside the VM of `make test-vcan` "
                                   "(scripts/vcan_vm.py sets ASSG_VCAN=1)")
    for item in items:
        if Path(str(item.fspath)).parent == Path(__file__).parent:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def iface() -> str:
    return os.environ.get("ASSG_VCAN_IFACE", "vcan0")


@pytest.fixture(scope="session")
def out_dir() -> Path:
    p = Path(os.environ.get("ASSG_VCAN_OUT", "/tmp/assg-vcan"))
    p.mkdir(parents=True, exist_ok=True)
    return p


@dataclass(frozen=True)
class Bins:
    can_echo: Path
    assg_ecu: Path
    assg_ecu_float: Path
    python: Path


@pytest.fixture(scope="session")
def bins() -> Bins:
    b = Bins(can_echo=ROOT / "build/linux/can_echo", assg_ecu=ROOT / "build/linux/assg_ecu",
             assg_ecu_float=ROOT / "build/linux/assg_ecu-float", python=ROOT / ".venv/bin/python")
    for p in (b.can_echo, b.assg_ecu):
        if not p.exists():
            pytest.fail(f"{p} is not built (make can-echo fw-linux)")
    return b


class Background:
    """Background processes of one test; each is SIGTERMed (then killed) at teardown."""

    def __init__(self):
        self.procs: list[subprocess.Popen] = []

    def start(self, argv, *, ready: str | None = None, timeout: float = 5.0, **kw) -> subprocess.Popen:
        """Start argv (stdout/stderr piped, text).  With `ready`, wait until a stdout line starts with it."""
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        p = subprocess.Popen([str(a) for a in argv], text=True, **kw)
        self.procs.append(p)
        if ready is not None:
            end = time.monotonic() + timeout
            while True:
                left = end - time.monotonic()
                if left <= 0 or not select.select([p.stdout], [], [], left)[0]:
                    raise AssertionError(f"{argv[0]} did not print {ready!r} within {timeout} s")
                line = p.stdout.readline()
                if line == "":
                    raise AssertionError(f"{argv[0]} exited: {p.wait()} {p.stderr.read()}")
                if line.startswith(ready):
                    break
        return p

    @staticmethod
    def stop(p: subprocess.Popen, sig=signal.SIGTERM, timeout: float = 10.0) -> tuple[str, str]:
        """Signal p and collect its output; the exit code is p.returncode."""
        if p.poll() is None:
            p.send_signal(sig)
        try:
            return p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            return p.communicate()

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                self.stop(p, timeout=5.0)


@pytest.fixture
def bg():
    b = Background()
    yield b
    b.close()


@pytest.fixture
def socketcan_bus(iface):
    import can
    bus = can.Bus(interface="socketcan", channel=iface)
    yield bus
    bus.shutdown()
