"""The virtual ECU's parameter store (--nv FILE) survives a kill right after a Save.

`build/linux/assg_ecu --can udp_multicast:GROUP:PORT --nv FILE` runs on a bus of
its own (a random group and port, so that runs on one host do not mix).  The
test, as the master (assg_tools.can.Ecu over python-can's udp_multicast), writes
a parameter, sends Save, waits two fresh Status frames (the tick that saved and
the store write after it are then over), and kills the process with SIGKILL:
no orderly exit, nothing flushed at the end.  A new process started on the same
FILE must come up with the saved value; the file must have been replaced, not
rewritten in place (its inode changes at every Save), and no temporary file
may be left next to it.  A file that is not a store of this build is refused
with a clear message and left as it was.
"""
import os
import signal
import subprocess
from pathlib import Path

import can
import pytest

from assg_tools.can import Ecu, EcuTimeout

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"
PARAM = "pid.pid.kp"

# slow: about 30 s of vECU runs; make check leaves it to make test
pytestmark = [pytest.mark.needs_build(str(ECU), "fw-linux"), pytest.mark.slow]


@pytest.fixture
def bus_addr(mcast_addr):
    return mcast_addr


def _start(nv: Path, addr) -> subprocess.Popen:
    group, port = addr
    return subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--nv", str(nv)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _kill(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGKILL)
    p.wait(timeout=10)


def _save_and_kill(p: subprocess.Popen, m: Ecu, value: float) -> float:
    m.status(timeout=10)                      # the ECU is on the bus
    got = m.write_param(PARAM, value, timeout=5)
    m.save()
    m.status(fresh=True, timeout=5)           # a Status after the Save ...
    m.status(fresh=True, timeout=5)           # ... and one more: the saving tick is over
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=10)
    return got


def test_save_survives_sigkill(tmp_path, bus_addr):
    nv = tmp_path / "ecu.nv"
    group, port = bus_addr
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
        p = _start(nv, bus_addr)
        try:
            default = m.read_param(PARAM, timeout=10)
            first = _save_and_kill(p, m, default * 1.5)
        finally:
            _kill(p)
        assert nv.exists(), "no store file after a Save: the store is written only at an orderly exit"
        inode1 = nv.stat().st_ino
        assert nv.stat().st_size == 12 * (1 + 256)  # a flag byte and 256 bytes per store page, one per parameter page

        p = _start(nv, bus_addr)
        try:
            assert m.read_param(PARAM, timeout=10) == first     # came back from the file
            second = _save_and_kill(p, m, default * 0.5)
        finally:
            _kill(p)
        assert nv.stat().st_ino != inode1, "the file was rewritten in place, not replaced"

        p = _start(nv, bus_addr)
        try:
            assert m.read_param(PARAM, timeout=10) == second
        finally:
            p.send_signal(signal.SIGTERM)
            p.wait(timeout=10)
    assert sorted(os.listdir(tmp_path)) == ["ecu.nv"], "a temporary file was left behind"


def test_foreign_file_refused_and_kept(tmp_path, bus_addr):
    nv = tmp_path / "ecu.nv"
    junk = b"not a parameter store\n" * 3
    nv.write_bytes(junk)
    p = _start(nv, bus_addr)
    try:
        _, err = p.communicate(timeout=20)
    finally:
        _kill(p)
    assert p.returncode != 0
    assert str(nv) in err and "not this build's store" in err
    assert nv.read_bytes() == junk


def test_saved_node_id_takes_effect_at_the_next_start(tmp_path, bus_addr):
    """docs/protocol.md: a node id written over CAN is stored by a Save and takes effect at the next
    start.  The old vECU's --node default (1) overrode the stored can.node_id: it came back on node 1,
    read 1, and the next Save lost the 5.  --node given still wins (and is not stored)."""
    nv = tmp_path / "ecu.nv"
    group, port = bus_addr
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus:
        notifier = can.Notifier(bus, [], timeout=0.1)   # a bus has one Notifier: the three Ecus share it
        try:
            with Ecu(bus, node=1, notifier=notifier) as n1, Ecu(bus, node=5, notifier=notifier) as n5, \
                    Ecu(bus, node=7, notifier=notifier) as n7:
                _node_id_restarts(nv, bus_addr, n1, n5, n7)
        finally:
            notifier.stop()


def _node_id_restarts(nv: Path, bus_addr, n1: Ecu, n5: Ecu, n7: Ecu) -> None:
    group, port = bus_addr
    p = _start(nv, bus_addr)
    try:
        n1.status(timeout=10)
        assert n1.write_param("can.node_id", 5, timeout=5) == 5
        n1.save()
        n1.status(fresh=True, timeout=5)          # the saving tick is over
        n1.status(fresh=True, timeout=5)
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
    p = _start(nv, bus_addr)                      # no --node: the stored node id
    try:
        assert n5.read_param("can.node_id", timeout=10) == 5
        n5.save()                                 # a Save on node 5 keeps the 5
        n5.status(fresh=True, timeout=5)
        n5.status(fresh=True, timeout=5)
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--nv", str(nv), "--node", "7"],
                         cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert n7.read_param("can.node_id", timeout=10) == 7   # --node overrides the store
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
    p = _start(nv, bus_addr)                      # the store still says 5
    try:
        assert n5.read_param("can.node_id", timeout=10) == 5
        with pytest.raises(EcuTimeout):           # and nothing answers on node 1
            n1.read_param("can.node_id", timeout=1.0, retries=0)
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)


def test_a_corrupted_page_should_show_on_diagnostics_page_9(tmp_path, bus_addr):
    """One bit of page 3 (the PID page) flipped in the --nv file: the next start loads that page's
    defaults, keeps every other saved page, and says so on Diagnostics page 9 (read with cantools
    through python-can): StoreFailedPages has bit 3, one CRC error, no read error; the file store
    has no counters of its own (StoreStatsValid 0); a power-on start."""
    nv = tmp_path / "ecu.nv"
    group, port = bus_addr
    other = "mon.stuck_ms"                                  # the monitors page (1)
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
        p = _start(nv, bus_addr)
        try:
            default = m.read_param(PARAM, timeout=10)
            kept = m.write_param(other, m.read_param(other, timeout=5) + 50, timeout=5)
            assert m.diagnostics(timeout=5)["StoreFailedPages"] == 0   # a new store: every page blank
            _save_and_kill(p, m, default * 1.5)
        finally:
            _kill(p)
        raw = bytearray(nv.read_bytes())
        page_bytes = 1 + 256                                # nv_file.h: a flag byte and the page
        assert raw[3 * page_bytes] == 1                     # page 3 was written
        raw[3 * page_bytes + 1 + 20] ^= 0x04                # one bit of its payload (after the 12-byte header)
        nv.write_bytes(bytes(raw))

        p = _start(nv, bus_addr)
        try:
            d = m.diagnostics(timeout=10, fresh=True)         # from this process, not the last
            assert m.read_param(PARAM, timeout=5) == default   # page 3: its defaults
            assert m.read_param(other, timeout=5) == kept      # the monitors page: the saved value
        finally:
            _kill(p)
    assert d["StoreFailedPages"] == 1 << 3
    assert (d["StoreCrcErrors"], d["StoreIoErrors"], d["StoreForeign"], d["StoreInvalid"]) == (1, 0, 0, 0)
    assert (d["StoreStatsValid"], d["StoreBadRecords"], d["StoreFlashErrors"]) == (0, 0, 0)
    assert d["SaveIoErrors"] == 0
    assert d["ResetCause"] == 0                             # PowerOn: the vECU's every start
