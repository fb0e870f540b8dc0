"""The virtual ECU on a real SocketCAN interface (make test-vcan, inside the VM).

- The Python tools (the Ecu API over python-can's socketcan interface) drive
  build/linux/assg_ecu --can socketcan:vcan0: parameters, controller, sine, RUN.
- can-utils interoperate: candump records the ECU's frames (decoded with
  cantools), cansend sends an E2E-sealed Enable; with nobody keeping the
  master alive, the ECU stops safely (FAULT MasterTimeout, motor command 0).
- Load: 60 s with every telemetry message at its maximum rate (every tick);
  candump must see every frame the ECU sent, and the ECU must have refused
  none.  The command-to-telemetry latency (ParamRequest -> ParamResponse round
  trip) is measured; both go to OUT/bench_vcan.md, which scripts/vcan_vm.py
  copies to results/bench_vcan.md.

The VM emulates its CPU (TCG), so the ECU runs on a slowed clock (ACCEL: one
1 ms control tick takes 1/ACCEL ms of wall time) to keep its period.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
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
    with can.Bus(interface="socketcan", channel=iface) as bus, Ecu(bus, node=1, timeout=3.0) as ecu:
        st = ecu.status(timeout=5)
        assert st.mode == "Idle"
        assert ecu.write_param("pid.pid.kp", 11.0) == pytest.approx(11.0)
        assert ecu.read_param("pid.pid.kp") == pytest.approx(11.0)
        ecu.select("ASSG")
        ecu.set_reference("sine")
        with ecu.keepalive(0.1):
            ecu.enable()
            time.sleep(3.0)
            st = ecu.status(fresh=True, timeout=3)
            assert st.mode == "Run" and st.ref_shape == "Sine" and st.master_alive
            fast = ecu.telemetry["TelemetryFast"]
            assert abs(fast["Error"]) < 5.0  # mm: tracking
            ecu.disable()
        assert ecu.wait_mode("Idle", timeout=5).mode == "Idle"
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
    time.sleep(1.0)  # to IDLE
    log = out_dir / "candump_ecu.log"
    with open(log, "w") as f:
        dump = bg.start(["candump", "-L", iface], stdout=f)
    time.sleep(0.3)
    enable = seal(db, "Command", 0, Request=1, Controller=15)
    subprocess.run(["cansend", iface, f"{enable.arbitration_id:03X}#{bytes(enable.data).hex().upper()}"],
                   check=True, timeout=5)
    # RUN, then FAULT MasterTimeout after can.master_timeout_ms (500 ms of ECU time)
    time.sleep(0.5 / ACCEL + 2.0)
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


def test_max_rate_telemetry_loses_no_frame_and_latency_is_measured(bg, bins, iface, out_dir):
    db = cantools.database.load_file(str(DBC))
    log = out_dir / "candump_load.log"
    # candump first: it must see the ECU's very first frame.  -r: a 16 MiB receive
    # buffer (root in the VM: SO_RCVBUFFORCE), so that a receiver descheduled by the
    # emulated CPU for a while does not overflow its socket queue; -d: it reports
    # frames the kernel had to drop on its socket
    with open(log, "w") as f:
        dump = bg.start(["candump", "-L", "-d", "-r", str(16 << 20), iface], stdout=f)
    time.sleep(0.5)
    p = start_ecu(bg, bins, iface, "--set", "can.telem_fast_ms=1", "--set", "can.telem_ctl_ms=1",
                  "--set", "can.status_ms=1", "--set", "can.master_timeout_ms=0")
    time.sleep(0.5)
    # latency: ParamRequest (read) -> ParamResponse, on the bus with the load
    rtt = []
    with can.Bus(interface="socketcan", channel=iface) as bus:
        bus.set_filters([{"can_id": 0x221, "can_mask": 0x7FF}])
        t_end = time.monotonic() + LOAD_S
        n = 0
        while time.monotonic() < t_end:
            if n < 200:
                req = seal(db, "ParamRequest", n % 15, Op=0, Kind=0, ParamId=73, ValueReal=0.0)
                t0 = time.monotonic()
                bus.send(req)
                while True:
                    r = bus.recv(1.0)
                    assert r is not None, "no ParamResponse within 1 s"
                    if (r.data[1] & 0x0F) == n % 15:
                        rtt.append(time.monotonic() - t0)
                        break
                n += 1
                time.sleep(0.05)
            else:
                time.sleep(0.2)
    time.sleep(0.5)
    m = ecu_metrics(bg, p)
    time.sleep(0.5)
    bg.stop(dump)
    ecu_ids = {msg.frame_id for msg in db.messages if "ECU" in msg.senders}
    lines = [ln for ln in log.read_text().splitlines() if ln.startswith("(")]
    seen = sum(1 for line in lines if int(line.split()[2].split("#")[0], 16) in ecu_ids)
    drops = [ln for ln in log.read_text().splitlines() if "DROPCOUNT" in ln or "dropped" in ln.lower()]
    ticks = m["ticks"]
    sim_s = ticks * 1e-3
    rate = m["can_tx"] / (sim_s / ACCEL)
    rtt_ms = sorted(x * 1e3 for x in rtt)
    med, p99 = statistics.median(rtt_ms), rtt_ms[int(0.99 * (len(rtt_ms) - 1))]
    text = "\n".join([
        "# SocketCAN load and latency (make test-vcan, vcan0 in a QEMU/TCG VM)", "",
        f"- Every telemetry message at its maximum rate (every control tick), the ECU clock at {ACCEL}x real time "
        f"(the VM emulates its CPU): {LOAD_S:.0f} s of wall time, {ticks} ticks.",
        f"- The ECU sent {m['can_tx']} frames ({rate:.0f} frames/s of wall time), refused {m['can_tx_fail']}; "
        f"candump saw {seen} of them: {m['can_tx'] - seen} lost.",
        f"- Command-to-telemetry latency, ParamRequest to ParamResponse through the ECU's control task, "
        f"{len(rtt_ms)} requests under that load: median {med:.2f} ms, 99th percentile {p99:.2f} ms, "
        f"max {rtt_ms[-1]:.2f} ms of wall time (the ECU answers in the tick after the frame arrives: one tick is "
        f"{1.0 / ACCEL:.1f} ms of wall time here).",
        f"- ECU overruns {m['overruns']}, late starts {m['late_starts']}; candump's socket drops reported: "
        f"{drops[-1] if drops else 'none'}.", ""])
    (out_dir / "bench_vcan.md").write_text(text)
    print(text)
    assert m["can_tx_fail"] == 0
    assert seen == m["can_tx"], f"candump saw {seen} of {m['can_tx']} frames"
    assert len(rtt_ms) == 200
