"""The Linux port's socketcan transport on a real SocketCAN interface (make test-vcan).

build/linux/can_echo (the transport code of assg_ecu) echoes every frame with
id + 1.  Peers: can-utils (cansend, candump) and python-can's socketcan
interface.  The kernel filters (CAN_RAW_FILTER) must pass only the node's
standard data frames.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import time

import can
import pytest
from test_ecu_vcan import start_candump


def candump(bg, iface, n, log):
    """candump -L of the next n frames into log (started and ready when this returns)."""
    if shutil.which("candump") is None:
        pytest.fail("candump (can-utils) is not installed: make deps")
    with open(log, "w") as f:  # candump has its own copy of the descriptor
        return start_candump(bg, iface, ["candump", "-L", "-n", str(n), "-T", "5000", iface], stdout=f)


def frames_of(log):
    """'(ts) vcan0 123#DEADBEEF' -> ['123#DEADBEEF', ...]"""
    with open(log) as f:
        return [line.split()[2] for line in f if line.strip()]


def counters(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def wait_for(bus, arb_id, timeout=3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = bus.recv(max(0.0, end - time.monotonic()))
        if m is not None and m.arbitration_id == arb_id and not m.is_extended_id:
            return m
    return None


def test_a_cansend_frame_comes_back_to_candump_with_id_plus_one(bg, bins, iface, out_dir):
    echo = bg.start([bins.can_echo, "--can", f"socketcan:{iface}", "--filter", "0x123:0x7FF"], ready="ready")
    log = out_dir / "candump_cansend_echo.log"
    dump = candump(bg, iface, 2, log)
    subprocess.run(["cansend", iface, "123#DEADBEEF"], check=True, timeout=5)
    dump.wait(timeout=10)
    got = frames_of(log)
    print(got)
    assert got == ["123#DEADBEEF", "124#DEADBEEF"]
    out, err = bg.stop(echo)
    assert echo.returncode == 0, err
    c = counters(out)
    assert c["can_rx"] == 1 and c["can_tx"] == 1 and c["can_malformed"] == 0 and c["can_tx_fail"] == 0


def test_frames_sent_by_the_transport_reach_candump(bg, bins, iface, out_dir):
    log = out_dir / "candump_send.log"
    dump = candump(bg, iface, 4, log)
    echo = bg.start([bins.can_echo, "--can", f"socketcan:{iface}", "--timeout", "0.5",
                     "--send", "321#0102", "--send", "7FF#", "--send", "12345678#AABBCCDDEEFF0011",
                     "--send", "123#R"])
    echo.wait(timeout=10)
    dump.wait(timeout=10)
    got = frames_of(log)
    print(got)
    # can-utils 2020.11 prints a remote frame with its length as 123#R0 (older: 123#R)
    assert got[:3] == ["321#0102", "7FF#", "12345678#AABBCCDDEEFF0011"]
    assert got[3].startswith("123#R")
    assert echo.returncode == 0


def test_python_can_socketcan_frames_are_echoed_with_the_same_data(bg, bins, iface, socketcan_bus):
    echo = bg.start([bins.can_echo, "--can", f"socketcan:{iface}", "--filter", "0x100:0x700"], ready="ready")
    for n in range(9):
        data = bytes(range(0x10 + n, 0x10 + 2 * n))
        socketcan_bus.send(can.Message(arbitration_id=0x100 + n, data=data, is_extended_id=False))
        m = wait_for(socketcan_bus, 0x101 + n)
        assert m is not None, f"no echo of {0x100 + n:#x}"
        assert bytes(m.data) == data and m.dlc == n and not m.is_remote_frame
    out, err = bg.stop(echo)
    c = counters(out)
    print(c)
    assert c["can_rx"] == 9 and c["can_tx"] == 9
    assert c["can_own"] == 0, "socketcan does not deliver our own frames (CAN_RAW_RECV_OWN_MSGS off)"


def test_the_kernel_filters_pass_only_the_nodes_standard_data_frames(bg, bins, iface, socketcan_bus):
    echo = bg.start([bins.can_echo, "--can", f"socketcan:{iface}", "--node", "5"], ready="ready")
    for m in (can.Message(arbitration_id=0x106, data=b"\x01", is_extended_id=False),  # node 6
              can.Message(arbitration_id=0x200, data=b"\x01", is_extended_id=False),  # not a master id
              can.Message(arbitration_id=0x105, data=b"\x01", is_extended_id=True),   # extended
              can.Message(arbitration_id=0x105, dlc=1, is_remote_frame=True, is_extended_id=False)):
        socketcan_bus.send(m)
    # no sleep: the echo reads its socket in order, so the echo of this frame, sent after the four
    # above, shows that whatever of them reached its socket has been read (and counted) too
    socketcan_bus.send(can.Message(arbitration_id=0x165, data=b"\x42", is_extended_id=False))
    m = wait_for(socketcan_bus, 0x166)
    assert m is not None and bytes(m.data) == b"\x42"
    out, _ = bg.stop(echo)
    c = counters(out)
    print(c)
    assert c["can_rx"] == 1 and c["echoes"] == 1
    assert c["can_filtered"] == 0, "the kernel dropped them: user space never saw them"


def test_a_missing_or_wrong_interface_is_explained(bins):
    r = subprocess.run([bins.can_echo, "--can", "socketcan:vcan9"], capture_output=True, text=True, timeout=10)
    print(r.stderr)
    assert r.returncode == 1
    assert "no such interface" in r.stderr and "ip link add dev vcan9 type vcan" in r.stderr
    r = subprocess.run([bins.can_echo, "--can", "socketcan:lo"], capture_output=True, text=True, timeout=10)
    print(r.stderr)
    assert r.returncode == 1 and "not a CAN interface" in r.stderr


def test_the_virtual_ecu_runs_on_socketcan_and_reports_its_counters(bg, bins, iface, socketcan_bus):
    """assg_ecu --can socketcan: what its protocol layer sends is on the bus, SIGTERM ends the
    run, and the transport counters are in the --metrics line."""
    node = 2
    ecu = bg.start([bins.assg_ecu, "--can", f"socketcan:{iface}", "--node", str(node), "--metrics"])
    seen = set()
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        m = socketcan_bus.recv(0.2)
        if m is not None:
            seen.add(m.arbitration_id)
    out, err = bg.stop(ecu)
    assert ecu.returncode == 0, err
    metrics = json.loads(out.strip().splitlines()[-1])
    print(sorted(hex(i) for i in seen), {k: v for k, v in metrics.items() if k.startswith("can") or k in
                                         ("ticks", "overruns", "late_starts", "exec_us_max")})
    assert metrics["can"] == f"socketcan:{iface}" and metrics["can_node"] == node
    assert metrics["can_tx_fail"] == 0 and metrics["can_rx_err"] == 0 and metrics["can_malformed"] == 0
    assert metrics["mode"] == "IDLE", "nobody on the bus asked for RUN"
    assert metrics["can_own"] == 0 and metrics["can_filtered"] == 0
    assert len(seen) > 0 if metrics["can_tx"] > 0 else not seen, "what the ECU sent is what candump-side saw"
