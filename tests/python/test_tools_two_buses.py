"""The tools talk only to their own ECU: two vECUs on two groups of one port, two vECUs on one node.

python-can 4.6.1's udp_multicast bus binds ("", port), and Linux delivers to such a socket the
datagrams of every group joined on that port by any socket of the host: a tool on group B heard the
vECU on group A as its own ECU (issue 28: `assg-ctl -c ...32 status` printed the .31 ECU's Status;
`enable --hold` on one ECU saw the other's IDLE and stopped; the logs mixed both).

Two `build/linux/assg_ecu` on groups A and B of the same UDP port, both node 1, told apart by their
controller (A PID, B ASSG, selected over each one's own group); a third group C of that port has no
ECU.  Each CLI (assg-ctl, assg-log, assg-monitor) must see only the ECU of its group, and nothing on C.

Then two vECUs on one group as node 1: each tool must say so and stop (exit status 4; assg-plot 1 on
the log), not take two ECUs' frames for one's.
"""
from __future__ import annotations

import csv
import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import can
import pytest

from assg_tools.can import Ecu

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"
BIN = Path(sys.executable).parent

pytestmark = [pytest.mark.needs_build(ECU, "fw-linux"), pytest.mark.needs_build(BIN / "assg-ctl", "venv")]


def _groups(mcast_addr) -> tuple[list[str], int]:
    g, port = mcast_addr
    a, b, c, d = g.split(".")
    base = f"{a}.{b}.{c}."
    last = int(d)
    return [base + str(2 + (last - 2 + k * 80) % 249) for k in range(3)], port


def _start(group: str, port: int) -> subprocess.Popen:
    return subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--node", "1"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()


def _tool(name: str, group: str, port: int, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / name), "-i", "udp_multicast", "-c", group, "--bus-arg", f"port={port}", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def two_groups(mcast_addr):
    """vECU PID on group A, vECU ASSG on group B (same port), group C empty."""
    (ga, gb, gc), port = _groups(mcast_addr)
    procs = [_start(ga, port), _start(gb, port)]
    try:
        for g, ctl in ((ga, "PID"), (gb, "ASSG")):
            with Ecu.open("udp_multicast", g, node=1, timeout=10, bus_kwargs={"port": port}) as m:
                m.status(timeout=10)                         # the vECU is up: readiness, no sleep
                assert m.select(ctl).controller == ctl
        yield (ga, gb, gc), port
    finally:
        _stop(procs)


@pytest.mark.slow  # the vECU fixtures take ~3 s each: make test runs these, make check does not
def test_ctl_talks_only_to_the_ecu_of_its_group(two_groups):
    (ga, gb, gc), port = two_groups
    for g, ctl in ((ga, "PID"), (gb, "ASSG")):
        for _ in range(3):  # the first Status heard: with the old bus it was either ECU's
            r = _tool("assg-ctl", g, port, "status", "--json")
            assert r.returncode == 0, r.stderr
            assert json.loads(r.stdout)["controller"] == ctl, (g, r.stdout)
    r = _tool("assg-ctl", gc, port, "-t", "0.5", "status")
    assert r.returncode == 3, (r.returncode, r.stdout, r.stderr)    # nobody on C: a timeout, not A's Status
    assert r.stderr.count("\n") == 1 and "no Status from node 1" in r.stderr
    # RUN on B for 2 s while A idles: A's IDLE Status must not end it ("the ECU left RUN: mode IDLE")
    r = _tool("assg-ctl", gb, port, "enable", "--hold", "2")
    assert r.returncode == 0, r.stderr
    assert "Run" in r.stdout and "ASSG" in r.stdout


@pytest.mark.slow
def test_log_records_only_its_group(two_groups, tmp_path):
    (ga, gb, gc), port = two_groups
    out = tmp_path / "b.csv"
    r = _tool("assg-log", gb, port, "--duration", "1.5", "-q", "--decoded", str(out))
    assert r.returncode == 0, r.stderr
    rows = [x for x in csv.DictReader(out.open()) if x["message"] == "Status"]
    assert len(rows) >= 8, len(rows)                                   # 10 Hz for 1.5 s
    assert {x["Status.Controller"] for x in rows} == {"ASSG"}, {x["Status.Controller"] for x in rows}
    ticks = [int(x["Status.Tick"]) for x in rows]
    assert ticks == sorted(set(ticks)), ticks                          # one ECU's tick sequence
    empty = tmp_path / "c.csv"
    r = _tool("assg-log", gc, port, "--duration", "1.0", "-q", "--decoded", str(empty))
    assert r.returncode == 0, r.stderr
    assert "0 frames" in r.stderr, r.stderr


@pytest.mark.slow
def test_monitor_shows_only_its_group(two_groups):
    (ga, gb, gc), port = two_groups
    r = _tool("assg-monitor", ga, port, "--once", "--window", "1.5")
    assert r.returncode == 0, r.stderr
    state = next(x for x in r.stdout.splitlines() if x.startswith("State"))
    assert "controller PID" in state, r.stdout
    frames = next(x for x in r.stdout.splitlines() if x.startswith("Frames"))
    m = re.match(r"Frames\s+(\d+) seen, (\d+) of node 1, (\d+) other", frames)
    assert m and int(m[1]) == int(m[2]) > 0 and int(m[3]) == 0, frames  # nothing of another ECU
    r = _tool("assg-monitor", gc, port, "--once", "--window", "1.0")
    assert r.returncode == 1, r.stdout                                 # nothing on C
    assert r.stderr.strip() == "assg-monitor: nothing from node 1 in 1 s", r.stderr


@pytest.fixture
def twins(mcast_addr):
    """Two vECUs on one group, both node 1."""
    group, port = mcast_addr
    procs = [_start(group, port), _start(group, port)]
    try:
        with Ecu.open("udp_multicast", group, node=1, timeout=10, bus_kwargs={"port": port}) as m:
            m.telemetry.wait("Status", timeout=10)
        yield group, port
    finally:
        _stop(procs)


def _one_error_line(r: subprocess.CompletedProcess, prog: str) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"{prog}: error: ") and "two ECUs answer as node 1" in lines[0], lines[0]
    return lines[0]


@pytest.mark.slow
def test_two_ecus_as_one_node_stop_every_tool(twins, tmp_path):
    group, port = twins
    for cmd in (["enable", "--hold", "5"], ["enable"]):
        r = _tool("assg-ctl", group, port, *cmd)
        assert r.returncode == 4, (cmd, r.returncode, r.stdout, r.stderr)
        _one_error_line(r, "assg-ctl")
    # and both were left disabled: neither is in RUN (a Disable to both, not a MasterTimeout FAULT)
    from assg_tools.can.dbc import load_db
    status = load_db().get_message_by_name("Status")
    modes = []
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus:
        while len(modes) < 6:  # three periods of both ECUs' Status
            m = bus.recv(5.0)
            assert m is not None, "no Status from the two vECUs"
            if m.arbitration_id == status.frame_id:
                modes.append(str(status.decode(m.data)["Mode"]))
    assert set(modes) == {"Idle"}, modes
    r = _tool("assg-monitor", group, port, "--once", "--window", "5")
    assert r.returncode == 4, (r.returncode, r.stdout, r.stderr)
    _one_error_line(r, "assg-monitor")
    log = tmp_path / "twins.csv"
    r = _tool("assg-log", group, port, "--duration", "10", "-q", "--decoded", str(log))
    assert r.returncode == 4, (r.returncode, r.stderr)
    _one_error_line(r, "assg-log")
    r = subprocess.run([str(BIN / "assg-plot"), str(log), "-o", str(tmp_path)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    _one_error_line(r, "assg-plot")


def test_own_group_only_drops_datagrams_queued_before_it(mcast_addr):
    """A datagram of another group queued before the filter went on is dropped by its destination."""
    from assg_tools.can.busopt import own_group_only
    (ga, gb, _), port = _groups(mcast_addr)
    with can.Bus(interface="udp_multicast", channel=ga, port=port) as a, \
            can.Bus(interface="udp_multicast", channel=gb, port=port) as b:
        b.send(can.Message(arbitration_id=0x241, data=[1], is_extended_id=False))
        b.send(can.Message(arbitration_id=0x242, data=[2], is_extended_id=False))  # b hears it: both queued
        assert b.recv(2.0) is not None and b.recv(2.0) is not None
        own_group_only(a)
        mine = can.Bus(interface="udp_multicast", channel=ga, port=port)
        try:
            mine.send(can.Message(arbitration_id=0x243, data=[3], is_extended_id=False))
            got = a.recv(2.0)
        finally:
            mine.shutdown()
        assert got is not None and got.arbitration_id == 0x243, got
        assert a.assg_foreign_datagrams == 2
