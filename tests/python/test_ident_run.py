"""The identification experiment over CAN (issue 21, assg_tools.ident_run) against the virtual ECU
running a hidden plant (a scenario with [plant] overrides and a 3 ms sensor delay, read only by
the vECU).  The run writes the chirp and the telemetry periods, runs PID (its gains halved, the
default --gain-scale) with the Ident shape,
records the bus with python-can's Logger and puts every parameter back; the recording must hold
TelemetryFast at the 1 ms it asked for and Status frames with RefShape Ident.  Readiness is the
ECU's first Status (no sleeps).  On the old code there was no Ident shape (the DBC has no such
value: the run is refused) and no ident_run module."""
import signal
import subprocess
from pathlib import Path

import can
import pytest

from assg_tools import ident_run
from assg_tools.can import Ecu
from assg_tools.can.dbc import load_db

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"

pytestmark = [pytest.mark.needs_build(str(ECU), "fw-linux"), pytest.mark.slow]

HIDDEN = """[scenario]
name = hidden
duration_s = 60
control_period_us = 1000
seed = 1
[trajectory]
shape = hold
offset_m = 0.25
[noise]
quantisation_m = 1e-6
[plant]
fluid.bulk_modulus_pa = 8e8
mechanics.mass_kg = 25
mechanics.viscous_friction_n_per_m_per_s = 1400
motor.time_constant_s = 0.015
mechanics.coulomb_friction_n = 100
mechanics.stribeck_friction_n = 100
[sensor]
delay_s = 0.003
"""


def test_the_experiment_runs_the_chirp_logs_it_at_1_ms_and_restores_the_parameters(tmp_path, mcast_addr, capsys):
    group, port = mcast_addr
    scn = tmp_path / "hidden.ini"
    scn.write_text(HIDDEN)
    log = tmp_path / "ident.blf"
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--scenario", str(scn)],
                         cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
            m.status(timeout=10)                                     # ready
            before = {n: m.read_param(n, timeout=5) for n in
                      ("can.telem_fast_ms", "can.telem_ctl_ms", "ref.ident_f1_hz", "ref.ident_duration_s")}
        rc = ident_run.main(["-i", "udp_multicast", "-c", group, "--bus-arg", f"port={port}", "--log", str(log),
                             "--duration", "3", "--f1", "2", "--settle", "0.5"])
        err = capsys.readouterr().err
        assert rc == 0, err                                          # without --out: the log only
        with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
            after = {n: m.read_param(n, timeout=5) for n in before}
            assert m.status(timeout=5).mode == "Idle"
        assert after == before
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
    db = load_db(None)
    fast = db.get_message_by_name("TelemetryFast").frame_id        # the DBC gives node 1's ids
    status = db.get_message_by_name("Status")
    t_fast, shapes, ref, pos, t_ident = [], set(), [], [], []
    tf = db.get_message_by_name("TelemetryFast")
    for msg in can.LogReader(str(log)):
        if msg.arbitration_id == fast:
            t_fast.append(msg.timestamp)
            d = tf.decode(msg.data)
            ref.append((msg.timestamp, d["Reference"]))
            pos.append((msg.timestamp, d["Position"]))
        elif msg.arbitration_id == status.frame_id:
            st = status.decode(msg.data)
            shapes.add(str(st["RefShape"]))
            if str(st["RefShape"]) == "Ident" and str(st["Mode"]) == "Run":
                t_ident.append(msg.timestamp)
    assert "Ident" in shapes, shapes
    # the chirp in RUN (the Status frames with Ident; outside RUN the reference follows the
    # piston): 2 mm around the 250 mm working point, the piston close (a 3.5 s window of the
    # Status frames, which come every 100 ms)
    ref = [v for t, v in ref if t_ident[0] + 0.2 <= t <= t_ident[-1]]
    pos = [v for t, v in pos if t_ident[0] + 0.2 <= t <= t_ident[-1]]
    assert len(ref) > 2000, len(ref)
    assert 249.5 < sum(ref) / len(ref) < 250.5
    assert max(ref) == pytest.approx(252.0, abs=0.02) and min(ref) == pytest.approx(248.0, abs=0.02)
    # the piston follows within 2 mm of the chirp's range under the halved PID (measured 247.2 ..
    # 252.8 mm; the committed PID's full gains ring at 236 .. 262 mm on this plant)
    assert max(pos) - min(pos) > 3.0 and 246.0 < min(pos) and max(pos) < 254.0, (min(pos), max(pos))
    # 3.5 s in RUN at 1 ms, and some IDLE before and after: at least 3000 frames (a busy host
    # delays frames, it does not drop them: the counts, not the gaps, are checked)
    assert len(t_fast) >= 3000, len(t_fast)
    span = t_fast[-1] - t_fast[0]
    assert len(t_fast) / span > 500.0, (len(t_fast), span)

