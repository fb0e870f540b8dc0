"""The virtual ECU on a real SocketCAN interface (make test-vcan, inside the VM).

- The Python tools (the Ecu API over python-can's socketcan interface) drive
  build/linux/assg_ecu --can socketcan:vcan0: parameters, controller, sine, RUN.
- can-utils interoperate: candump records the ECU's frames (decoded with
  cantools), cansend sends an E2E-sealed Enable; with nobody keeping the
  master alive, the ECU stops safely (FAULT MasterTimeout, motor command 0).
- Load: 60 s with every telemetry message at its maximum rate (every tick);
  candump must see every frame the ECU sent, and the ECU must have refused
  none; a loss is located with the ECU's, the kernel's and candump's
  counters.  The command-to-telemetry latency (ParamRequest -> ParamResponse
  round trip) is measured; both go to OUT/bench_vcan.md, which scripts/vcan_vm.py
  copies to results/bench_vcan.md.

The VM emulates its CPU (TCG), so the ECU runs on a slowed clock (ACCEL: one
1 ms control tick takes 1/ACCEL ms of wall time) to keep its period.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import can
import cantools
import pytest

from assg_tools.can import Ecu, e2e

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "firmware" / "can" / "assg.dbc"
ACCEL = float(os.environ.get("ASSG_VCAN_ACCEL", "0.25"))
LOAD_S = float(os.environ.get("ASSG_VCAN_LOAD_S", "60"))
RUN_TICKS = 750  # 0.75 s of ECU time in RUN before the tracking check (the 3 s of wall time at ACCEL 0.25 it was)
STATUS_ID = 0x241  # Status of node 1
MOTOR_ID = 0x181   # TelemetryFast of node 1 (MotorCmd)


def can_receivers(iface: str) -> int:
    """The CAN_RAW sockets the kernel has registered on iface (/proc/net/can/rcvlist_*: one line per
    receive filter, with the device first and the protocol ("raw") last)."""
    n = 0
    for f in Path("/proc/net/can").glob("rcvlist_*"):
        for ln in f.read_text().splitlines():
            w = ln.split()
            n += len(w) >= 2 and w[0] == iface and w[-1] == "raw"
    return n


def start_candump(bg, iface: str, argv: list, timeout: float = 10.0, **kw):
    """Start candump (argv: its command line) and wait until the kernel lists its socket's
    receiver on iface: candump prints no ready line, and a frame sent before it has bound is not in
    its log. Readiness, not a sleep (the loop polls /proc every 10 ms, up to timeout)."""
    before = can_receivers(iface)
    p = bg.start(argv, **kw)
    end = time.monotonic() + timeout
    while can_receivers(iface) <= before:
        assert p.poll() is None, f"candump exited ({p.returncode}) before it bound to {iface}"
        assert time.monotonic() < end, f"candump's receiver on {iface} is not in /proc/net/can within {timeout} s"
        time.sleep(0.01)  # the poll interval of a wait with a timeout
    return p


def wait_first_status(iface: str, timeout: float = 60.0) -> None:
    """Readiness of an ECU just started: its first Status frame on the bus (an emulated CPU on a loaded
    host starts slowly)."""
    with can.Bus(interface="socketcan", channel=iface,
                 can_filters=[{"can_id": STATUS_ID, "can_mask": 0x7FF}]) as bus:
        end = time.monotonic() + timeout
        while bus.recv(max(0.0, end - time.monotonic())) is None:
            assert time.monotonic() < end, f"no Status frame from the ECU within {timeout} s"


def start_ecu(bg, bins, iface, *extra):
    # --set mon.overrun_limit=0: an emulated CPU misses deadlines now and then; count, do not fault
    return bg.start([bins.assg_ecu, "--can", f"socketcan:{iface}", "--scenario", ROOT / "scenarios/sine.ini",
                     "--accel", str(ACCEL), "--metrics", "--set", "mon.overrun_limit=0", *extra])


def ecu_metrics(bg, p) -> dict:
    out, err = bg.stop(p)
    assert p.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def test_the_tools_drive_the_ecu_over_socketcan(bg, bins, iface):
    p = start_ecu(bg, bins, iface)
    # timeout: the wait for each answer (ParamResponse, Status); an emulated CPU on a loaded host
    # answered a ParamRequest in more than 3 s (twice) at load 13
    with can.Bus(interface="socketcan", channel=iface) as bus, Ecu(bus, node=1, timeout=20.0) as ecu:
        st = ecu.status(timeout=20)
        assert st.mode == "Idle"
        assert ecu.write_param("pid.pid.kp", 11.0) == pytest.approx(11.0)
        assert ecu.read_param("pid.pid.kp") == pytest.approx(11.0)
        ecu.select("ASSG")
        ecu.set_reference("sine")
        with ecu.keepalive(0.1):
            t_run = ecu.enable().tick
            # tracking after the start's transient: a Status RUN_TICKS control ticks after the enable
            # (the ECU's own clock, whatever the VM's pace), not a sleep
            st = ecu.wait_status(lambda s: s.tick >= t_run + RUN_TICKS, timeout=RUN_TICKS * 1e-3 / ACCEL + 30.0,
                                 what=f"a Status {RUN_TICKS} ticks after the enable", fresh=True)
            assert st.mode == "Run" and st.ref_shape == "Sine" and st.master_alive
            fast = ecu.telemetry["TelemetryFast"]
            assert abs(fast["Error"]) < 5.0  # mm: tracking
            # IDLE in the tick after the Disable, seen in the next Status (can.status_ms of ECU time)
            ecu.disable()
        assert ecu.wait_mode("Idle", timeout=30.0).mode == "Idle"
    m = ecu_metrics(bg, p)
    assert m["fault"] == "none" and m["can_tx_fail"] == 0


def seal(db, name: str, counter: int, node: int = 1, **sig) -> can.Message:
    msg = db.get_message_by_name(name)
    fid = msg.frame_id - 1 + node
    data = msg.encode({**sig, "CRC": 0, "Counter": counter}, strict=True)
    return can.Message(arbitration_id=fid, data=e2e.protect(fid, data, counter), is_extended_id=False)


def test_cansend_enable_without_keepalive_stops_safely_and_candump_decodes(bg, bins, iface, out_dir):
    db = cantools.database.load_file(str(DBC))
    p = start_ecu(bg, bins, iface)
    wait_first_status(iface)  # the ECU is up (IDLE)
    log = out_dir / "candump_ecu.log"
    with open(log, "w") as f:
        dump = start_candump(bg, iface, ["candump", "-L", iface], stdout=f)
    enable = seal(db, "Command", 0, Request=1, Controller=15)
    subprocess.run(["cansend", iface, f"{enable.arbitration_id:03X}#{bytes(enable.data).hex().upper()}"],
                   check=True, timeout=5)
    # RUN, then FAULT MasterTimeout after can.master_timeout_ms (500 ms of ECU time): wait until candump
    # has logged a Status FAULT and, after it, a TelemetryFast with the command at 0 (candump -L flushes
    # each frame), with a timeout of 4x the ECU-time figure at the VM's pace
    timeout = 4 * 0.5 / ACCEL + 30.0
    end = time.monotonic() + timeout
    while True:
        seen_fault = stopped = False
        for line in log.read_text().splitlines():
            w = line.split()
            if len(w) != 3 or "#" not in w[2]:
                continue  # a line candump is still writing
            ident, data = w[2].split("#", 1)
            if len(data) % 2:
                continue
            if int(ident, 16) == STATUS_ID and str(db.decode_message(STATUS_ID, bytes.fromhex(data))["Mode"]) == "Fault":
                seen_fault = True
            elif seen_fault and int(ident, 16) == MOTOR_ID:
                stopped = db.decode_message(MOTOR_ID, bytes.fromhex(data))["MotorCmd"] == 0.0
        if stopped:
            break
        assert time.monotonic() < end, f"candump logged no FAULT Status and MotorCmd 0 after it within {timeout} s"
        time.sleep(0.05)  # the poll interval of a wait with a timeout
    bg.stop(dump)
    m = ecu_metrics(bg, p)
    assert m["mode"] == "FAULT" and m["fault"] == "master timeout", m
    # candump's log decodes with cantools: the ECU went RUN, then FAULT with the
    # code MasterTimeout, and its command ramped to 0
    modes, faults, cmds = [], [], []
    for line in log.read_text().splitlines():
        _, _, frame = line.split()
        ident, data = frame.split("#")
        fid = int(ident, 16)
        if fid == 0x241:
            s = db.decode_message(fid, bytes.fromhex(data))
            modes.append(str(s["Mode"]))
            faults.append(str(s["Fault"]))
        elif fid == 0x181:
            cmds.append(db.decode_message(fid, bytes.fromhex(data))["MotorCmd"])
    assert "Run" in modes and modes[-1] == "Fault" and faults[-1] == "MasterTimeout", (modes[-5:], faults[-5:])
    assert cmds and cmds[-1] == 0.0


def iface_counters(iface: str) -> dict[str, int]:
    """The kernel's counters of the interface (vcan: every frame written to it is one tx_packet)."""
    d = Path("/sys/class/net") / iface / "statistics"
    return {k: int((d / k).read_text()) for k in ("tx_packets", "rx_packets", "tx_dropped", "rx_dropped")}


def candump_log(workdir: Path) -> tuple[list[str], int]:
    """candump -l's log in workdir: its frame lines and the total of its socket drops (DROPCOUNT lines)."""
    logs = sorted(workdir.glob("candump-*.log"))
    assert logs, f"candump wrote no log in {workdir}"
    lines = logs[-1].read_text().splitlines()
    drops = 0
    for ln in lines:
        m = re.search(r"DROPCOUNT: .*\(total drops (\d+)\)", ln)
        if m:
            drops = max(drops, int(m.group(1)))
    return [ln for ln in lines if ln.startswith("(")], drops


def test_max_rate_telemetry_loses_no_frame_and_latency_is_measured(bg, bins, iface, out_dir):
    """Every frame the ECU sends at its maximum telemetry rate reaches candump, and where one is lost the
    counters say where: the ECU's (tx, tx_fail), the kernel's (vcan0 tx_packets: frames the interface
    carried), candump's socket (its DROPCOUNT, SO_RXQ_OVFL) and candump's log.

    The harness keeps up on a loaded machine: candump writes with -l (buffered, to a local tmpfs; -L on
    stdout flushes every frame), has a 16 MiB receive buffer (-r; root: SO_RCVBUFFORCE) and a higher
    priority (nice -10), and is not stopped: it drains its queue and ends by itself after -T ms without a
    frame.  ASSG_ECU_TEST_DROP_TX=N (scripts/vcan_vm.py passes it to the VM) makes the ECU lose its N-th
    frame, to see this test fail and name the place."""
    db = cantools.database.load_file(str(DBC))
    work = Path(tempfile.mkdtemp(prefix="candump-"))  # the VM's /tmp (tmpfs), not the shared OUT
    c0 = iface_counters(iface)
    # candump first: it must see the ECU's very first frame.  -d: it reports the frames the kernel dropped
    # on its socket (one DROPCOUNT line with the running total at the next frame after a drop)
    dump = start_candump(bg, iface, ["nice", "-n", "-10", "candump", "-l", "-d", "-r", str(16 << 20), "-T", "15000",
                                     iface], cwd=work)
    p = start_ecu(bg, bins, iface, "--set", "can.telem_fast_ms=1", "--set", "can.telem_ctl_ms=1",
                  "--set", "can.status_ms=1", "--set", "can.master_timeout_ms=0")
    # latency: ParamRequest (read) -> ParamResponse, on the bus with the load
    rtt = []
    ours = 0  # frames this test writes to the bus
    with can.Bus(interface="socketcan", channel=iface) as bus:
        # the ECU is up when its Status comes (an emulated CPU on a loaded host starts slowly)
        bus.set_filters([{"can_id": 0x241, "can_mask": 0x7FF}])
        t_up = time.monotonic() + 60.0
        while (st := bus.recv(1.0)) is None and time.monotonic() < t_up and p.poll() is None:
            pass
        assert st is not None, f"no Status from the ECU within 60 s (exit code {p.poll()})"
        bus.set_filters([{"can_id": 0x221, "can_mask": 0x7FF}])
        t_end = time.monotonic() + LOAD_S
        n = 0
        while time.monotonic() < t_end:
            if n < 200:
                req = seal(db, "ParamRequest", n % 15, Op=0, Kind=0, ParamId=73, ValueReal=0.0)
                t0 = time.monotonic()
                bus.send(req)
                ours += 1
                while True:
                    r = bus.recv(10.0)  # slack: an emulated CPU on a loaded host stalls now and then
                    if r is None:
                        out, err = bg.stop(p)
                        pytest.fail(f"no ParamResponse to request {n} within 10 s; the ECU (exit {p.returncode}): "
                                    f"{out[-2000:]} {err[-2000:]}")
                    if (r.data[1] & 0x0F) == n % 15:
                        rtt.append(time.monotonic() - t0)
                        break
                n += 1
                time.sleep(0.05)  # the pace of the latency probes (a rate, not a synchronisation)
            else:
                time.sleep(0.2)  # the rest of the load window: the ECU sends, the test waits for the window's end
        m = ecu_metrics(bg, p)
        # one last frame after the ECU's: candump reports a drop only with the next frame it receives
        bus.send(can.Message(arbitration_id=0x7FF, data=b"END", is_extended_id=False))
        ours += 1
    try:
        dump.wait(timeout=600)  # it drains what is queued, then -T ends it
    except subprocess.TimeoutExpired:
        bg.stop(dump)
        pytest.fail("candump did not finish draining its queue within 600 s")
    c1 = iface_counters(iface)
    lines, dropped = candump_log(work)
    shutil.copytree(work, out_dir / "candump_load", dirs_exist_ok=True)
    ecu_ids = {msg.frame_id for msg in db.messages if "ECU" in msg.senders}
    seen = sum(1 for line in lines if int(line.split()[2].split("#")[0], 16) in ecu_ids)
    carried = c1["tx_packets"] - c0["tx_packets"] - ours  # the ECU's frames that vcan0 carried
    ticks = m["ticks"]
    sim_s = ticks * 1e-3
    rate = m["can_tx"] / (sim_s / ACCEL)
    rtt_ms = sorted(x * 1e3 for x in rtt)
    med, p99 = statistics.median(rtt_ms), rtt_ms[int(0.99 * (len(rtt_ms) - 1))]
    text = "\n".join([
        "# SocketCAN load and latency (make test-vcan, vcan0 in a QEMU/TCG VM)", "",
        f"- Every telemetry message at its maximum rate (every control tick), the ECU clock at {ACCEL}x real time "
        f"(the VM emulates its CPU): {LOAD_S:.0f} s of wall time, {ticks} ticks.",
        f"- Where the frames went: the ECU sent {m['can_tx']} ({rate:.0f} frames/s of wall time) and could not "
        f"send {m['can_tx_fail']}; vcan0 carried {carried} of them; candump's socket dropped {dropped}; its log "
        f"holds {seen}: {m['can_tx'] - seen} lost.",
        f"- The ECU's receive side: {m['can_rx']} master frames read, {m['can_rx_dropped']} dropped by the kernel "
        f"(SO_RXQ_OVFL), receive buffer {m['can_rcvbuf']} bytes granted.",
        f"- Command-to-telemetry latency, ParamRequest to ParamResponse through the ECU's control task, "
        f"{len(rtt_ms)} requests under that load: median {med:.2f} ms, 99th percentile {p99:.2f} ms, "
        f"max {rtt_ms[-1]:.2f} ms of wall time (the ECU answers in the tick after the frame arrives: one tick is "
        f"{1.0 / ACCEL:.1f} ms of wall time here).",
        f"- ECU overruns {m['overruns']}, late starts {m['late_starts']}.", ""])
    (out_dir / "bench_vcan.md").write_text(text)
    print(text)
    where = []
    if m["can_tx_fail"]:
        where.append(f"the ECU could not send {m['can_tx_fail']} frames (its socket refused them: can_tx_fail)")
    if carried != m["can_tx"]:
        where.append(f"the ECU counted {m['can_tx']} frames sent but vcan0 carried {carried}: "
                     f"{m['can_tx'] - carried} lost in the ECU's transmit path, before the kernel")
    if dropped:
        where.append(f"the harness lost {dropped}: candump's socket queue overflowed (its DROPCOUNT)")
    if seen + dropped != carried:
        where.append(f"{carried - seen - dropped} frames that vcan0 carried are neither in candump's log nor in "
                     f"its drop count")
    assert not where, f"candump saw {seen} of the {m['can_tx']} frames the ECU sent: " + "; ".join(where)
    assert m["can_rx_dropped"] == 0, f"the kernel dropped {m['can_rx_dropped']} master frames for the ECU"
    assert len(rtt_ms) == min(n, 200) and n > 0  # every request answered
