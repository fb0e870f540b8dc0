"""End to end over python-can's udp_multicast bus, with the real virtual ECU.

`build/linux/assg_ecu --can udp_multicast:GROUP` runs the firmware with the
plant in-process, in real time.  The console scripts drive it as a user would:
`assg-ctl` sets the fast telemetry to every tick, then runs the paper's
sinusoid with ASSG for 10 s; `assg-log` records the bus meanwhile (BLF plus a
decoded CSV).  The tracking RMSE decoded from the log (the Error signal while
Status says Run) must match a SIL run of the same scenario and build
(`assg_sil --fixed`, 10 s) within RMSE_TOL.

Then bad frames (wrong CRC, stale counter, wrong DLC, out-of-range values) go
to the idle ECU: each is rejected and counted in Diagnostics by its reason,
and the ECU keeps its mode, controller and parameters.

Each test uses its own multicast group, so runs on one host do not mix.
"""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"
SIL = ROOT / "build" / "host" / "assg_sil"
BIN = Path(sys.executable).parent
# The ECU runs the SIL's reference and controller in the same fixed point.  What
# differs from the SIL run: the sensor noise sequence is shifted by the ticks the
# ECU idled before the master started the run (about a second), and the Error
# signal is against the measured position, rounded to 1 um.  Measured: ratio
# 1.0007 for ASSG, 1.012 PID, 1.008 SMCPID (docs/notes/can_runs.md).
# ASSG_E2E_CONTROLLER=pid|fpid|smcpid runs another controller.
RMSE_TOL = 0.02
E2E_CTL = os.environ.get("ASSG_E2E_CONTROLLER", "assg")
# The log against the ECU's own RMSE of the same run (true position, every tick
# of RUN, which lasts the tool's 10 s of wall-clock time plus up to ~0.2 s)
SELF_TOL = 0.02

pytestmark = [pytest.mark.needs_build(ECU, "fw-linux"), pytest.mark.needs_build(SIL, "sil-bin"),
              pytest.mark.needs_build(BIN / "assg-ctl", "venv")]


@pytest.fixture
def group(mcast_addr):
    return mcast_addr[0]  # python-can's default port: assg-ctl -c GROUP


@pytest.fixture
def ecu(group, tmp_path):
    # fast telemetry every tick, so that the log holds every sample of the run; the plant held
    # outside RUN (--freeze-idle), so that the run starts from the SIL's initial state however long
    # the tools take to start (an idle EHA creeps by its pump leakage: 1.9 mm/s on this plant)
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}", "--scenario", str(ROOT / "scenarios" / "sine.ini"),
                          "--set", "can.telem_fast_ms=1", "--metrics", "--freeze-idle"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    yield p
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=10)


def ctl(group, *args, timeout=60):
    r = subprocess.run([str(BIN / "assg-ctl"), "-i", "udp_multicast", "-c", group, *args],
                       capture_output=True, text=True, timeout=timeout)
    return r


def sil_rmse(tmp_path) -> float:
    src = (ROOT / "scenarios" / "sine.ini").read_text()
    assert "duration_s = 20" in src
    scn = tmp_path / "sine10.ini"
    scn.write_text(src.replace("duration_s = 20", "duration_s = 10"))
    r = subprocess.run([str(SIL), "--scenario", str(scn), "--controller", E2E_CTL, "--fixed"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["rmse_m"] * 1e3


def run_rmse_from_log(path: Path, n_run: int = 10000) -> tuple[float, int, float]:
    """RMSE of the Error signal over the run: Status (10 Hz) says roughly when RUN
    started; the first sample of the run is the first non-zero Error there (in
    IDLE the reference follows the measurement, so Error is exactly 0), and the
    run is n_run samples long (fast telemetry every 1 ms tick)."""
    rows = list(csv.DictReader(path.open()))
    run = [float(r["time"]) for r in rows if r["message"] == "Status" and r["Status.Mode"] == "Run"]
    assert run, "no Status frame with Mode Run in the log"
    t_first = min(run)
    fast = [(float(r["time"]), float(r["TelemetryFast.Error"])) for r in rows if r["message"] == "TelemetryFast"]
    i0 = next(i for i, (t, e) in enumerate(fast) if t >= t_first - 0.3 and e != 0.0)
    seg = fast[i0:i0 + n_run]
    e = np.array([x[1] for x in seg])
    return float(np.sqrt(np.mean(e ** 2))), len(e), seg[-1][0] - seg[0][0]


@pytest.mark.slow  # a 10 s run in real time
def test_a_logged_sine_run_should_match_the_sil(group, ecu, tmp_path):
    log = subprocess.Popen([str(BIN / "assg-log"), "-i", "udp_multicast", "-c", group, "--duration", "13",
                            "--progress", "0", str(tmp_path / "run.blf"), "--decoded", str(tmp_path / "run.csv")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    r = ctl(group, "run", "--shape", "sine", "--controller", E2E_CTL, "--duration", "10", "--quiet")
    assert r.returncode == 0, r.stderr
    _, err = log.communicate(timeout=30)
    assert log.returncode == 0, err
    print(err.strip().splitlines()[-1])
    assert "dropped by the kernel" not in err, err  # the harness lost frames: say so, not a wrong RMSE
    rmse, n, span = run_rmse_from_log(tmp_path / "run.csv")
    ref = sil_rmse(tmp_path)
    ecu.send_signal(signal.SIGTERM)
    out, _ = ecu.communicate(timeout=10)
    own = json.loads(out.strip().splitlines()[-1])
    assert own["fault"] == "none" and own["can_malformed"] == 0
    # the ECU's own RMSE covers every tick of its RUN (own["steps"]: 10 s of the tool plus its wall-clock
    # delays, longer on a loaded machine): compare the log over the same ticks
    rmse_same, n_same, _ = run_rmse_from_log(tmp_path / "run.csv", n_run=own["steps"])
    assert n_same == own["steps"], (n_same, own["steps"])
    assert abs(rmse_same / (own["rmse_m"] * 1e3) - 1.0) < SELF_TOL, (rmse_same, own["rmse_m"], own["steps"])
    print(f"decoded RMSE {rmse:.5f} mm over {n} samples ({span:.2f} s in Run); ECU's own {own['rmse_m'] * 1e3:.5f} mm; "
          f"SIL {ref:.5f} mm; ratio to the SIL {rmse / ref:.4f}")
    assert n == 10000, "fast telemetry every tick: 10000 samples in the 10 s run"
    assert 9.0 <= span <= 11.0  # wall-clock spacing of the frames (real time, with jitter)
    assert abs(rmse / ref - 1.0) < RMSE_TOL, (rmse, ref)
    # the BLF log reads back with python-can and holds the same frames
    import can
    with can.BLFReader(str(tmp_path / "run.blf")) as rd:
        n_blf = sum(1 for _ in rd)
    assert n_blf > n


def test_bad_frames_should_be_rejected_and_counted_and_change_nothing(group, ecu):
    import can
    from assg_tools.can import Ecu
    from assg_tools.can import e2e
    with can.Bus(interface="udp_multicast", channel=group) as bus, Ecu(bus, node=1) as m, m.keepalive(0.1):
        # the keep-alive holds the E2E sequence: after the master timeout of silence
        # the ECU would take any counter as the start of a new session
        st0 = m.status(timeout=3)
        assert st0.mode == "Idle"
        kp0 = m.read_param("pid.pid.kp")
        d0 = m.diagnostics(fresh=True, timeout=3)
        db = m.db

        def sealed(name: str, counter: int, **sig) -> can.Message:
            msg = db.get_message_by_name(name)
            data = bytearray(msg.encode({**sig, "CRC": 0, "Counter": counter}, strict=False))
            return can.Message(arbitration_id=msg.frame_id, data=e2e.protect(msg.frame_id, bytes(data), counter),
                               is_extended_id=False)

        with m._tx_lock:  # no keep-alive in between: c is the counter the ECU expects next
            c = m.counter()
            bad_crc = sealed("Command", c, Request=1, Controller=0)
            bad_crc.data[0] ^= 0xFF
            stale = sealed("Command", (c + 9) % 15, Request=1, Controller=0)
            long_dlc = sealed("Command", c, Request=1, Controller=0)
            long_dlc.data = long_dlc.data + bytearray(4)
            long_dlc.dlc = 8
            shape9 = sealed("Reference", c, Shape=9, HasLevel=0, Level=0.0)
            far = sealed("Setpoint", c, Position=900.0)
            for f in (bad_crc, stale, long_dlc, shape9, far):
                bus.send(f)
            time.sleep(0.05)
        bad_write = None
        try:
            m.write_param("pid.pid.kp", -5.0)
        except Exception as exc:  # ParamError with the result Range
            bad_write = exc
        assert bad_write is not None and "Range" in str(bad_write)
        d1 = m.diagnostics(fresh=True, timeout=3)
        st1 = m.status(timeout=3, fresh=True)
        delta = {k: d1[k] - d0[k] for k in ("RejectedCrc", "RejectedCounter", "RejectedLength", "RejectedRange")}
        print("rejections:", delta)
        assert delta == {"RejectedCrc": 1, "RejectedCounter": 1, "RejectedLength": 1, "RejectedRange": 3}
        assert st1.mode == "Idle" and st1.controller == st0.controller and st1.fault == st0.fault
        assert m.read_param("pid.pid.kp") == pytest.approx(kp0)
