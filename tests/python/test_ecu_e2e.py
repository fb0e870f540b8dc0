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
import re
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
STATUS_ID = 577  # Status of node 1 (firmware/can/assg.dbc)


def wait_ecu_ready(group: str, port: int | None = None, timeout: float = 15.0) -> None:
    """Readiness of a vECU just started: wait for its first Status frame on the bus (not a sleep)."""
    import can
    from assg_tools.can import busopt
    kw = {"port": port} if port is not None else {}
    deadline = time.monotonic() + timeout
    with busopt.own_group_only(can.Bus(interface="udp_multicast", channel=group, **kw)) as bus:
        while time.monotonic() < deadline:
            m = bus.recv(timeout=0.2)
            if m is not None and m.arbitration_id == STATUS_ID:
                return
    raise AssertionError(f"the vECU on {group}:{port or 'default port'} sent no Status frame within {timeout} s")


def wait_logger_ready(proc: subprocess.Popen, timeout: float = 15.0) -> None:
    """Readiness of assg-log (run with --progress): its first progress line that counts frames
    received, read from its stderr (not a sleep)."""
    import select
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stderr], [], [], 0.2)
        if ready:
            line = proc.stderr.readline()
            if not line:
                break
            if re.search(r"\b[1-9][0-9]* frames", line):
                return
    raise AssertionError(f"assg-log printed no progress line with frames within {timeout} s")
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
    wait_ecu_ready(group)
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
                            "--progress", "0.2", str(tmp_path / "run.blf"), "--decoded", str(tmp_path / "run.csv")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_logger_ready(log)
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
            # no sleep: the vECU reads the bus in order, and its answer to the parameter write below
            # shows that it has read these frames first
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


# ---- issue 25: the reference the ECU follows is the commanded shape ---------------------------
# The paper's sinusoid (ref.sine_*: 250 + 100 sin(2 pi 0.5 t) mm) started 50 mm below its start
# point, at the default limits (ref.v_max_mm_s 1000, ref.a_max_mm_s2 2000).  The documented joining
# time (firmware/app/ecu_ref.h): E0 = 50 mm, D0 = 314.16 mm/s (the sine's start speed),
# R' = 15/16 (2000 - 987) = 950 mm/s^2, V = 1000 - 314 = 686 mm/s:
# D0 / R' + 2 sqrt((E0 + D0^2 / (2 R')) / R') + 10 ms = 0.331 + 0.655 + 0.010 = 1.00 s.
SINE_OFF, SINE_AMP, SINE_F = 250.0, 100.0, 0.5
JOIN_S = 1.0
ENVELOPE_TOL = 0.5  # the tolerance; TelemetryFast.Reference has 0.01 mm resolution


@pytest.fixture
def ecu_port(mcast_addr):
    """A vECU on a group and a port of the test's own (other vECUs on the host, on other groups of
    python-can's default port, are heard by a socket bound to that port: issue 28)."""
    group, port = mcast_addr
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--scenario",
                          str(ROOT / "scenarios" / "sine.ini"), "--set", "can.telem_fast_ms=1", "--freeze-idle"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_ecu_ready(group, port)
    yield group, port
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=10)


def ctlp(gp, *args, timeout=60):
    group, port = gp
    return subprocess.run([str(BIN / "assg-ctl"), "-i", "udp_multicast", "-c", group, "--bus-arg", f"port={port}",
                           *args], capture_output=True, text=True, timeout=timeout)


def fast_run(path: Path, n_run: int) -> tuple[np.ndarray, float]:
    """Reference of the n_run ticks of the (only) run of a log with telemetry every tick, and the
    position just before it: the run starts at the first non-zero Error (in IDLE the reference is
    the measurement)."""
    rows = list(csv.DictReader(path.open()))
    fast = [(float(r["TelemetryFast.Reference"]), float(r["TelemetryFast.Error"]), float(r["TelemetryFast.Position"]))
            for r in rows if r["message"] == "TelemetryFast"]
    i0 = next(i for i, x in enumerate(fast) if x[1] != 0.0)
    seg = fast[i0:i0 + n_run]
    assert i0 > 0 and len(seg) == n_run, f"{len(seg)} samples of the run in the log, {n_run} expected"
    return np.array([x[0] for x in seg]), fast[i0 - 1][2]


def sil_limited_reference(tmp_path: Path, start_mm: float, n: int) -> np.ndarray:
    """The SIL's reference for the same request: scenarios/sine.ini through the ECU's limiter
    ([trajectory] limiter = ecu), started at start_mm."""
    src = (ROOT / "scenarios" / "sine.ini").read_text()
    assert "phase_rad = 0\n" in src and "duration_s = 20" in src
    scn = tmp_path / "sine_limited.ini"
    scn.write_text(src.replace("duration_s = 20", f"duration_s = {n / 1000:g}")
                   .replace("phase_rad = 0\n", f"phase_rad = 0\nlimiter = ecu\nstart_m = {start_mm / 1000:.6f}\n"))
    out = tmp_path / "sil.csv"
    r = subprocess.run([str(SIL), "--scenario", str(scn), "--controller", E2E_CTL, "--fixed", "--csv", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return np.array([float(row["ref_m"]) * 1e3 for row in csv.DictReader(out.open())])


@pytest.mark.slow  # 1.5 s to move away, then a 4 s sine, in real time
def test_a_sine_started_away_should_stay_in_its_range_and_join_it(ecu_port, tmp_path):
    group, port = ecu_port
    r = ctlp(ecu_port, "run", "--shape", "hold", "--level", "200", "--duration", "1.5", "--quiet")
    assert r.returncode == 0, r.stderr  # the frozen idle plant then stays at 200 mm
    log = subprocess.Popen([str(BIN / "assg-log"), "-i", "udp_multicast", "-c", group, "--bus-arg", f"port={port}",
                            "--duration", "7",
                            "--progress", "0.2", str(tmp_path / "run.blf"), "--decoded", str(tmp_path / "run.csv")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_logger_ready(log)
    r = ctlp(ecu_port, "run", "--shape", "sine", "--duration", "4", "--quiet")
    assert r.returncode == 0, r.stderr
    _, err = log.communicate(timeout=30)
    assert log.returncode == 0, err
    assert "dropped by the kernel" not in err, err
    ref, y0 = fast_run(tmp_path / "run.csv", 3500)
    lo, hi = SINE_OFF - SINE_AMP, SINE_OFF + SINE_AMP
    print(f"reference {ref.min():.2f}..{ref.max():.2f} mm (commanded {lo:g}..{hi:g}), starting at {ref[0]:.2f} mm")
    assert abs(ref[0] - 200.0) < 1.0  # it started where the piston was, not at the shape
    # (1) the envelope: from the start point into the commanded range, never out of it
    assert ref.min() >= lo - ENVELOPE_TOL and ref.max() <= hi + ENVELOPE_TOL  # 200 mm is inside the range
    # (2) joined within the documented time, then the commanded shape itself (tick k of the run)
    k = np.arange(len(ref))
    best = None
    for k0 in range(-2, 3):  # the first logged sample is tick 0 or 1 of the run
        shape = SINE_OFF + SINE_AMP * np.sin(2 * np.pi * SINE_F * (k + k0) * 1e-3)
        dev = np.abs(ref - shape)
        off = np.flatnonzero(dev > 0.011)  # 0.01 mm telemetry resolution
        join = int(off[-1]) + 1 if off.size else 0
        if best is None or join < best[0]:
            best = (join, k0, dev)
    join, k0, dev = best
    rmse_shape = float(np.sqrt(np.mean(dev ** 2)))
    print(f"joined the commanded sine after {join} ms (bound {JOIN_S * 1e3:.0f} ms); RMSE of the reference against "
          f"the commanded shape {rmse_shape:.3f} mm over the run, {float(np.max(dev[join:])):.4f} mm max after joining")
    assert join <= JOIN_S * 1e3
    # (3) the ECU reports what it did: Diagnostics page 7
    d = ctlp(ecu_port, "diag", "--json", timeout=30)
    assert d.returncode == 0, d.stderr
    diag = json.loads(d.stdout)
    assert 0 < diag["RefShapeLimited"] * 10 <= join + 10, diag
    assert diag["RefWorst"] == pytest.approx(float(np.max(dev[:join])), abs=0.02), diag
    # (4) the SIL runs the same limiter ([trajectory] limiter = ecu): reference for reference, from the
    # position the vECU started at (logged to 0.01 mm)
    sil = sil_limited_reference(tmp_path, y0, 3500)
    gap = np.abs(sil[max(0, k0):len(ref) + min(0, k0)] - ref[max(0, -k0):len(ref) - max(0, k0)])
    print(f"SIL (limiter = ecu, start {y0:.2f} mm) against the vECU: {float(np.max(gap)):.4f} mm max, "
          f"{float(np.max(gap[join:])):.4f} mm after joining")
    assert float(np.max(gap)) < 0.1 and float(np.max(gap[join:])) < 0.011


def test_refusals_should_say_why_and_never_move_the_actuator(ecu_port):
    group, port = ecu_port
    import can
    from assg_tools.can import Ecu
    # a set-point while nothing streams: the tool refuses it (exit 1) and says why
    r = ctlp(ecu_port, "setpoint", "450")
    assert r.returncode == 1 and "only while it runs the Stream shape" in r.stderr, (r.returncode, r.stderr)
    # sent anyway: the ECU refuses it, counts it (RejectedState) and says why (page 8)
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m, \
            m.keepalive(0.1):
        d0 = m.diagnostics(fresh=True, timeout=3)
        m.send("Setpoint", Position=450.0)
        d1 = m.diagnostics(fresh=True, timeout=3)
        assert d1["RejectedState"] - d0["RejectedState"] == 1
        assert (d1["RejectSource"], d1["RejectReason"]) == (3, 4)  # Setpoint, State
    # then a Stream run without set-points holds where the piston is (issue 25: it went to 450 mm)
    r = ctlp(ecu_port, "run", "--shape", "stream", "--duration", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    # shapes and levels outside the window: one line that names the rule (issue 28, item 4)
    r = ctlp(ecu_port, "param", "set", "ref.step_mm", "505")
    assert r.returncode == 1, r.stderr
    assert "Envelope: every shape (and, in RUN, the piston and the reference) must stay within [0, 500] mm" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    r = ctlp(ecu_port, "param", "set", "ref.sine_offset_mm", "450")
    assert r.returncode == 1 and "[0, 500] mm" in r.stderr, r.stderr
    r = ctlp(ecu_port, "param", "set", "ref.sine_freq_hz", "1")
    assert r.returncode == 1 and "Infeasible" in r.stderr and "90 %" in r.stderr, r.stderr
    # the running controller's range: y_max 480 leaves 0..475 mm, a Step to 490 is refused before it faults
    r = ctlp(ecu_port, "param", "set", "assg.loop.y_max_mm", "480")
    assert r.returncode == 0, r.stderr
    r = ctlp(ecu_port, "run", "--shape", "step", "--level", "490", "--duration", "1")
    # refused by the tool before it is sent (the ECU would refuse it): a bad value, exit 2 (docs/tools.md)
    assert r.returncode == 2 and "[0, 475] mm" in r.stderr, r.stderr
    st = ctlp(ecu_port, "status")
    assert "mode Idle" in st.stdout and "fault None" in st.stdout, st.stdout
