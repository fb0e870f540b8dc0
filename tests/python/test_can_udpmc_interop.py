"""The Linux port's udp_multicast transport against the real python-can 4.6.1 bus.

build/linux/can_echo (firmware/port/linux/can_echo.c, the transport code of
assg_ecu) echoes every frame it receives with id + 1.  python-can's
udp_multicast bus sends to it and must see the echo with the same data; a
malformed datagram sent by a raw socket is counted and does not stop it.
Every test runs on its own UDP port, so that parallel runs (and other python-can
users of the default port 43113 on this host) do not cross.  IPv4 only: IPv6
multicast on lo alone does not work.
"""
from __future__ import annotations

import json
import os
import random
import select
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

import can
import msgpack
import pytest
from can.interfaces.udp_multicast.utils import pack_message, unpack_message

ROOT = Path(__file__).resolve().parents[2]
ECHO = ROOT / "build" / "linux" / "can_echo"
ECU = ROOT / "build" / "linux" / "assg_ecu"
GROUP = "239.74.163.2"

# python-can 4.6.1: pack_message(Message(arbitration_id=0x123, data=[1, 2, 3], is_extended_id=False,
# timestamp=1.5)); the C codec's test (tests/linux/test_can_udpmc.c) holds the same 157 bytes
PY_VECTOR = bytes.fromhex(
    "8ba974696d657374616d70cb3ff8000000000000ae6172626974726174696f6e5f6964cd0123ae69735f657874656e6465645f6964"
    "c2af69735f72656d6f74655f6672616d65c2ae69735f6572726f725f6672616d65c2a76368616e6e656cc0a3646c6303a46461"
    "7461c403010203a569735f6664c2ae626974726174655f737769746368c2b56572726f725f73746174655f696e64696361746f"
    "72c2")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def multicast_problem() -> str | None:
    """None if an IPv4 multicast datagram comes back to its sender here, else why not."""
    port = free_udp_port()
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx, \
                socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            rx.bind((GROUP, port))
            rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                          struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
            tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
            tx.sendto(b"probe", (GROUP, port))
            if not select.select([rx], [], [], 2.0)[0]:
                return f"a datagram sent to {GROUP}:{port} did not come back within 2 s (multicast loop)"
            rx.recv(64)
    except OSError as e:
        return f"IPv4 multicast to {GROUP} failed: {e} (no multicast route? `ip route add 224.0.0.0/4 dev lo`)"
    return None


@pytest.fixture(scope="module", autouse=True)
def _needs_multicast_and_echo():
    if not ECHO.exists():
        pytest.fail(f"{ECHO} is not built: run `make can-echo` (part of `make all`)")
    why = multicast_problem()
    if why is not None:
        pytest.fail(f"IPv4 multicast is not available on this machine, and these tests need it: {why}",
                    pytrace=False)


@pytest.fixture
def port():
    return free_udp_port()


class Echo:
    """can_echo in the background; stop() returns its counters (the JSON line)."""

    def __init__(self, spec: str, *args: str, timeout: float = 30.0):
        self.proc = subprocess.Popen([str(ECHO), "--can", spec, "--timeout", str(timeout), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self._readline(5.0)
        if not line.startswith("ready"):
            self.proc.kill()
            out, err = self.proc.communicate()
            raise AssertionError(f"can_echo did not start: {line!r} {out!r} {err!r}")

    def _readline(self, timeout: float) -> str:
        if select.select([self.proc.stdout], [], [], timeout)[0]:
            return self.proc.stdout.readline()
        return ""

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> dict:
        # no sleep: on SIGTERM can_echo reads what is already queued (its own echoes, which came
        # back with the replies the test has seen) before it prints its counters
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=10)
        assert self.proc.returncode == 0, err
        return json.loads(out.strip().splitlines()[-1])


def bus_for(port: int) -> can.BusABC:
    return can.Bus(interface="udp_multicast", channel=GROUP, port=port)


def wait_for(bus: can.BusABC, arb_id: int, timeout: float = 3.0) -> can.Message | None:
    """The next frame with this id.  python-can's own receiver raises on the malformed
    datagrams the tests send (and it hears its own frames): skip those."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            m = bus.recv(max(0.0, end - time.monotonic()))
        except can.CanError:
            continue
        if m is not None and m.arbitration_id == arb_id and not m.is_extended_id:
            return m
    return None


def silent_for(bus: can.BusABC, arb_ids: set[int], seconds: float) -> list[can.Message]:
    seen = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            m = bus.recv(max(0.0, end - time.monotonic()))
        except can.CanError:
            continue
        if m is not None and m.arbitration_id in arb_ids:
            seen.append(m)
    return seen


def _own_frames(bus: can.BusABC, arb_id: int, timeout: float) -> int:
    """How many frames with this id the bus has received: all that are queued, the first one waited
    for up to timeout."""
    n = 0
    while True:
        try:
            m = bus.recv(timeout)
        except can.CanError:
            continue
        if m is None:
            return n
        n += m.arbitration_id == arb_id and not m.is_extended_id
        timeout = 0.0


def raw_send(port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        s.sendto(data, (GROUP, port))


def test_python_can_frames_come_back_with_id_plus_one_and_the_same_data(port):
    echo = Echo(f"udp_multicast:{GROUP}:{port}")
    frames = [(0x123, bytes([1, 2, 3])), (0x000, b""), (0x7FE, bytes(range(0xF8, 0x100))), (0x7FF, b"\x55")]
    with bus_for(port) as bus:
        for arb_id, data in frames:
            bus.send(can.Message(arbitration_id=arb_id, data=data, is_extended_id=False))
            m = wait_for(bus, (arb_id + 1) & 0x7FF)
            assert m is not None, f"no echo of {arb_id:#x}"
            assert bytes(m.data) == data and m.dlc == len(data)
            assert not m.is_remote_frame and not m.is_fd
    c = echo.stop()
    print(c)
    assert c["can_rx"] == 4 and c["can_tx"] == 4 and c["echoes"] == 4
    assert c["can_own"] == 4, "its own echoes come back (multicast loop) and must be skipped"
    assert c["can_malformed"] == 0 and c["can_tx_fail"] == 0 and c["can_rx_err"] == 0


def test_a_malformed_datagram_is_counted_and_does_not_kill_the_receiver(port):
    echo = Echo(f"udp_multicast:{GROUP}:{port}")
    good = {"timestamp": 1.5, "arbitration_id": 0x123, "is_extended_id": False, "is_remote_frame": False,
            "is_error_frame": False, "channel": None, "dlc": 3, "data": b"\x01\x02\x03", "is_fd": False,
            "bitrate_switch": False, "error_state_indicator": False}
    bad = [
        b"\x00 random bytes \xc1\xff",                                       # not msgpack
        PY_VECTOR[:100],                                                   # truncated
        msgpack.packb({**good, "dlc": 4}, use_bin_type=True),                 # dlc != len(data)
        msgpack.packb({**good, "dlc": 9, "data": bytes(9)}, use_bin_type=True),  # len 9
        msgpack.packb({**good, "is_rx": True}, use_bin_type=True),            # unknown key
        msgpack.packb({**good, "arbitration_id": "0x123"}, use_bin_type=True),  # wrong type
        bytes([0x81, 0xA1, ord("x"), 0xDD, 0xFF, 0xFF, 0xFF, 0xFF]),          # a 4-G-element array header
    ]
    with bus_for(port) as bus:
        for d in bad:
            raw_send(port, d)
        # readiness, not a sleep: the echo reads in order, so the echo of a good frame sent after
        # the bad ones shows it has read them all, and is alive
        bus.send(can.Message(arbitration_id=0x200, data=b"\xaa\xbb", is_extended_id=False))
        m = wait_for(bus, 0x201)
        assert m is not None and bytes(m.data) == b"\xaa\xbb"
        assert echo.alive()
        raw_send(port, PY_VECTOR)  # the vector itself is a good frame: echoed as 0x124
        m = wait_for(bus, 0x124)
        assert m is not None and bytes(m.data) == b"\x01\x02\x03"
    c = echo.stop()
    print(c)
    assert c["can_malformed"] == len(bad)
    assert c["can_rx"] == 2 and c["echoes"] == 2


def test_filters_pass_only_the_nodes_standard_data_frames(port):
    echo = Echo(f"udp_multicast:{GROUP}:{port}", "--node", "5")  # 0x105, 0x125, 0x145, 0x165
    with bus_for(port) as bus:
        bus.send(can.Message(arbitration_id=0x106, data=b"\x01", is_extended_id=False))   # node 6
        bus.send(can.Message(arbitration_id=0x200, data=b"\x01", is_extended_id=False))   # not a master id
        bus.send(can.Message(arbitration_id=0x105, data=b"\x01", is_extended_id=True))    # extended
        bus.send(can.Message(arbitration_id=0x105, dlc=1, is_remote_frame=True, is_extended_id=False))
        echoes = [m for m in silent_for(bus, {0x106, 0x107, 0x201}, 0.3)
                  if m.arbitration_id != 0x106 or m.is_extended_id or m.is_remote_frame]
        assert echoes == [], "a filtered frame was echoed"  # (python hears its own 0x106 data frame)
        bus.send(can.Message(arbitration_id=0x145, data=b"\x42", is_extended_id=False))
        m = wait_for(bus, 0x146)
        assert m is not None and bytes(m.data) == b"\x42"
    c = echo.stop()
    print(c)
    assert c["can_rx"] == 1 and c["can_filtered"] == 4 and c["can_own"] == 1


def test_two_transports_on_one_host_hear_each_other_but_not_themselves(port):
    a = Echo(f"udp_multicast:{GROUP}:{port}", "--filter", "0x300:0x7FF")
    b = Echo(f"udp_multicast:{GROUP}:{port}", "--filter", "0x301:0x7FF")
    with bus_for(port) as bus:
        bus.send(can.Message(arbitration_id=0x300, data=b"\x01\x02", is_extended_id=False))
        m = wait_for(bus, 0x302)  # python -> A (0x301) -> B (0x302)
        assert m is not None and bytes(m.data) == b"\x01\x02"
    ca, cb = a.stop(), b.stop()
    print(ca, cb)
    assert ca["can_rx"] == 1 and cb["can_rx"] == 1
    assert ca["can_own"] == 1 and cb["can_own"] == 1
    assert ca["can_filtered"] == 1, "A drops B's 0x302"
    assert cb["can_filtered"] == 1, "B drops python's 0x300"


def test_the_vector_is_what_python_can_packs():
    m = can.Message(arbitration_id=0x123, data=[1, 2, 3], is_extended_id=False, timestamp=1.5)
    assert pack_message(m) == PY_VECTOR and len(PY_VECTOR) == 157


def test_the_c_encoder_writes_what_python_can_packs(port):
    """can_echo --send: the datagram, re-packed by python-can from its decoded fields, is byte-identical."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        rx.bind((GROUP, port))
        rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                      struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
        sent = ["123#010203", "7FF#", "000#0001020304050607", "1FFFFFFF#AA", "12345678#R"]
        args = [x for f in sent for x in ("--send", f)]
        t0 = time.time()
        echo = Echo(f"udp_multicast:{GROUP}:{port}", *args)
        got = []
        while len(got) < len(sent) and select.select([rx], [], [], 3.0)[0]:
            got.append(rx.recv(4096))
        echo.stop()
    assert len(got) == len(sent)
    for d in got:
        fields = msgpack.unpackb(d, raw=False)
        assert list(fields) == ["timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame",
                                "channel", "dlc", "data", "is_fd", "bitrate_switch", "error_state_indicator"]
        assert isinstance(fields["timestamp"], float) and abs(fields["timestamp"] - t0) < 10.0, "wall clock [s]"
        msg = unpack_message(d, check=True)
        assert pack_message(msg) == d
    ids = [unpack_message(d).arbitration_id for d in got]
    assert ids == [0x123, 0x7FF, 0x000, 0x1FFFFFFF, 0x12345678]
    rtr = unpack_message(got[-1])
    assert rtr.is_remote_frame and rtr.is_extended_id and rtr.dlc == 0


def _python_verdict(d: bytes) -> str:
    try:
        m = unpack_message(d, replace={"timestamp": 1.0}, check=True)  # as the bus does
    except Exception:  # noqa: BLE001 - any error is a rejection, as in python-can's bus
        return "err"
    return "unsup" if (m.is_error_frame or m.is_fd) else "ok"


def test_the_c_decoder_accepts_nothing_that_python_can_rejects():
    """A differential test: mutations of the vector and every field set to every
    kind of value, decoded by python-can (Message(check=True)) and by can_echo --decode.
    The C decoder is stricter on types (a flag must be a bool, the timestamp a number
    >= 0) but must never accept what python-can refuses, and must agree on what it accepts."""
    rnd = random.Random(20240611)
    cases = [PY_VECTOR]
    for _ in range(6000):
        m = bytearray(PY_VECTOR)
        for _ in range(rnd.randint(1, 3)):
            m[rnd.randrange(len(m))] = rnd.randrange(256)
        cases.append(bytes(m[:rnd.randint(1, len(m))]) if rnd.random() < 0.1 else bytes(m))
    base = msgpack.unpackb(PY_VECTOR, raw=False)
    values = [None, True, False, 0, 1, 3, 8, 9, 0x7FF, 0x800, 0x1FFFFFFF, -1, 1.5, -2.0, "x", "vcan0",
              b"\x01\x02\x03", b"", bytes(9), [1, 2, 3], {"a": 1}]
    for key in base:
        for v in values:
            cases.append(msgpack.packb({**base, key: v}, use_bin_type=True))
        cases.append(msgpack.packb({k: x for k, x in base.items() if k != key}, use_bin_type=True))
    cases.append(msgpack.packb({**base, "is_remote_frame": True, "data": b""}, use_bin_type=True))
    cases.append(msgpack.packb({**base, "is_fd": True, "dlc": 12, "data": bytes(12)}, use_bin_type=True))
    r = subprocess.run([str(ECHO), "--decode"], input="\n".join(c.hex() for c in cases) + "\n",
                       capture_output=True, text=True, timeout=60, check=True)
    lines = r.stdout.splitlines()
    assert len(lines) == len(cases)
    names = {0: "ok", -2: "err", -3: "unsup"}
    stricter = 0
    for d, line in zip(cases, lines):
        st, arb_id, ext, rtr, length, data = (line.split() + [""])[:6]
        ours, py = names[int(st)], _python_verdict(d)
        assert not (py == "err" and ours != "err"), f"python-can rejects, we accept: {d.hex()}"
        if ours == "err" and py != "err":
            stricter += 1
            continue
        assert ours == py, f"{d.hex()}: python {py}, ours {ours}"
        if ours == "ok":
            m = unpack_message(d, replace={"timestamp": 1.0}, check=True)
            assert (int(arb_id), bool(int(ext)), bool(int(rtr))) == (m.arbitration_id, m.is_extended_id,
                                                                     m.is_remote_frame)
            assert int(length) == m.dlc
            if not m.is_remote_frame:
                assert bytes.fromhex(data) == bytes(m.data)
    print(f"{len(cases)} datagrams, the C decoder is stricter on {stricter} (non-bool flags, negative timestamps)")


def test_the_virtual_ecu_runs_on_the_bus_and_counts_a_malformed_datagram(port):
    """assg_ecu --can: passive scenario driver, the transport counters in --metrics."""
    if not ECU.exists():
        pytest.fail(f"{ECU} is not built: run `make fw-linux`")
    proc = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{GROUP}:{port}", "--node", "3", "--metrics"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    from assg_tools.can import Ecu
    try:
        with bus_for(port) as bus, Ecu(bus, node=3, timeout=10.0) as master:
            master.status(timeout=10.0)  # readiness, not a sleep: the vECU's first Status frame
            raw_send(port, b"\xc1 not a frame")
            # the ECU reads its one socket in order: its answer to a parameter read sent after the
            # malformed datagram shows that it has read that one too
            master.read_param(next(iter(master.param_names())), timeout=10.0)
        assert proc.poll() is None, "the ECU died"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    m = json.loads(out.strip().splitlines()[-1])
    print({k: v for k, v in m.items() if k.startswith("can") or k in ("mode", "ticks")})
    assert m["can"] == f"udp_multicast:{GROUP}:{port}" and m["can_node"] == 3
    assert m["can_malformed"] == 1 and m["can_rx_err"] == 0 and m["can_tx_fail"] == 0
    assert m["mode"] == "IDLE", "nobody on the bus asked for RUN"
    # it ran its control task (ticks; its Status frames, which the test waited for, come from it)
    assert m["steps"] == 0 and m["ticks"] > 0 and m["can_tx"] > 0


def test_master_frames_the_kernel_drops_are_counted_not_silent(port):
    """A stalled ECU (SIGSTOP) with a small receive buffer (--can-rcvbuf 32768: about 80 datagrams) while
    python-can floods it with master frames: the kernel drops most of them, and the ECU counts every one it
    did not read (can_rx_dropped, SO_RXQ_OVFL/SO_MEMINFO) and reports the count on the bus (Diagnostics
    page 4 RxDropped).  The alive counter alone would not show this loss at all: no frame follows the gap."""
    from assg_tools.can import Ecu, e2e
    from assg_tools.can.dbc import load_db
    spec = f"udp_multicast:{GROUP}:{port}"
    ecu = subprocess.Popen([str(ECU), "--can", spec, "--can-rcvbuf", "32768", "--scenario",
                            str(ROOT / "scenarios" / "sine.ini"), "--metrics", "--set", "can.diag_ms=200"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    n_flood = 500
    db = load_db()
    cmd = db.get_message_by_name("Command")
    try:
        with bus_for(port) as bus:
            assert wait_for(bus, 0x241, timeout=10.0) is not None, "no Status from the ECU"
            os.kill(ecu.pid, signal.SIGSTOP)
            try:
                # the kernel hands each multicast datagram to every member socket at once, this bus's
                # own included (python-can hears its own frames): when this bus has received the last
                # frame of the flood, the stalled ECU's socket has been given all of them (queued or
                # dropped). Readiness, not a sleep: this bus is drained after each send (its own queue
                # must not overflow) and waited on for the last one, up to a timeout.
                heard = 0
                for i in range(n_flood):  # keep-alives (Request None), E2E-sealed, counters in sequence
                    raw = cmd.encode({"CRC": 0, "Counter": i % 15, "Request": 0, "Controller": 15})
                    bus.send(can.Message(arbitration_id=0x101, data=e2e.protect(0x101, raw, i % 15),
                                         is_extended_id=False))
                    heard += _own_frames(bus, 0x101, 0.0)
                end = time.monotonic() + 10.0
                while heard < n_flood and time.monotonic() < end:
                    heard += _own_frames(bus, 0x101, 0.1)
                assert heard == n_flood, f"this bus heard {heard} of its {n_flood} flood frames within 10 s"
            finally:
                os.kill(ecu.pid, signal.SIGCONT)
            with Ecu(bus, node=1, timeout=3.0) as master:
                # the bus's own queue may still hold pages sent before the stall: wait for a later set
                end = time.monotonic() + 15.0
                while True:
                    diag = master.diagnostics(fresh=True, timeout=10.0)
                    if diag["RxDropped"] > 0 or time.monotonic() > end:
                        break
    finally:
        if ecu.poll() is None:
            ecu.send_signal(signal.SIGTERM)
        out, err = ecu.communicate(timeout=20)
    assert ecu.returncode == 0, err
    m = json.loads(out.strip().splitlines()[-1])
    print(m, diag)
    assert "receive buffer 65536 bytes" in err and m["can_rcvbuf"] == 65536, err  # the grant, reported
    # every master frame the ECU did not read is counted; the drops may also hold its own looped-back frames
    assert m["can_rx_dropped"] >= n_flood - m["can_rx"] > 0, m
    assert m["can_rx_dropped"] <= n_flood + m["can_tx"], m
    # and the master sees it on the bus, in the ECU's Diagnostics
    assert n_flood - m["can_rx"] <= diag["RxDropped"] <= m["can_rx_dropped"], (diag, m)
