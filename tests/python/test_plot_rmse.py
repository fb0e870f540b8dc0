"""assg-plot's RMSE is the RMSE of each RUN phase, not of the whole log.

A synthetic run, encoded frame by frame with cantools from the DBC and written
with python-can (BLF) and with assg-log's decoded-CSV writer: 1 kHz TelemetryFast,
Status at 10 Hz; Idle (Error exactly 0, as the ECU's reference follows the
measurement outside RUN), a RUN phase, Idle, a second RUN phase, Idle.  The
expected RMSEs are numpy's over the samples the test put into each phase.
"""

from __future__ import annotations

import re

import can
import numpy as np
import pytest

from assg_tools.can import plot
from assg_tools.can.dbc import IdMap, load_db
from assg_tools.can.decode import DecodedCsvWriter
from test_can_fakeecu import DBC

# (mode, start, end) [s]: the true mode changes, between two Status frames
PHASES = [("Idle", 0.0, 1.0), ("Run", 1.0, 3.0), ("Idle", 3.0, 4.0), ("Run", 4.0, 5.5), ("Idle", 5.5, 6.5)]


def _mode_at(t: float) -> str:
    return next(m for m, a, b in PHASES if a <= t < b)


def _error_at(t: float) -> float:
    """Error [mm] on the signal's 1 um grid; never 0 in RUN, exactly 0 outside."""
    if _mode_at(t) != "Run":
        return 0.0
    amp = 0.9 if t < 3.0 else 0.4
    return round(amp * np.sin(2 * np.pi * 0.5 * t) + (0.5 if t < 3.0 else -0.3), 3) or 0.001


def _frames() -> tuple[list[can.Message], dict[int, np.ndarray]]:
    db = load_db(str(DBC))
    ids = IdMap(db, [1])
    tf, st = db.get_message_by_name("TelemetryFast"), db.get_message_by_name("Status")
    msgs, per_run = [], {1: [], 2: []}
    for k in range(6500):
        t = k * 1e-3 + 1e-4
        e = _error_at(t)
        if _mode_at(t) == "Run":
            per_run[1 if t < 3.0 else 2].append(e)
        data = tf.encode({"Reference": 250.0, "Position": 250.0 - e, "Error": e, "MotorCmd": 0.0})
        msgs.append(can.Message(timestamp=t, arbitration_id=ids.frame_id("TelemetryFast", 1), data=data,
                                is_extended_id=False))
        if k % 100 == 50:  # Status at 10 Hz, 50 ms off the mode changes
            data = st.encode({"Mode": _mode_at(t), "Controller": 3, "RefShape": 3, "SensorValid": 1,
                              "MasterAlive": 1, "RefLimited": 0, "Fault": 0, "Tick": k})
            msgs.append(can.Message(timestamp=t, arbitration_id=ids.frame_id("Status", 1), data=data,
                                    is_extended_id=False))
    return msgs, {i: np.asarray(v) for i, v in per_run.items()}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("plot")
    msgs, per_run = _frames()
    blf = d / "run.blf"
    with can.BLFWriter(str(blf)) as w:
        for m in msgs:
            w.on_message_received(m)
    dec = d / "run.csv"
    wr = DecodedCsvWriter(str(dec), load_db(str(DBC)), [1])
    for m in msgs:
        wr.on_message_received(m)
    wr.stop()
    return d, (blf, dec), per_run


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


@pytest.mark.parametrize("which", [0, 1], ids=["blf", "decoded_csv"])
def test_plot_should_print_the_rmse_of_each_run_phase(logs, which, capsys):
    d, srcs, per_run = logs
    src = srcs[which]
    assert plot.main([str(src), "-o", str(d / f"out{which}"), "--dbc", str(DBC)]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.startswith("tracking RMSE")]
    assert len(lines) == 2, out
    whole = _rms(np.concatenate([per_run[1], per_run[2], np.zeros(3000)]))
    for i, ln in enumerate(lines, start=1):
        m = re.search(rf"RUN phase {i} of 2, from ([0-9.]+) s, (\d+) samples over ([0-9.]+) s\): ([0-9.]+) mm", ln)
        assert m, ln
        t0, n, span, value = float(m.group(1)), int(m.group(2)), float(m.group(3)), float(m.group(4))
        assert n == per_run[i].size          # every RUN sample, no Idle sample
        assert abs(t0 - (1.0 if i == 1 else 4.0)) < 2e-3
        assert abs(span - (per_run[i].size - 1) * 1e-3) < 2e-3
        assert abs(value - _rms(per_run[i])) < 1e-5 * _rms(per_run[i])
        assert abs(value - whole) > 0.05      # not the whole log's RMSE (Idle zeros included)


def test_a_log_without_run_status_should_say_that_it_is_the_whole_log(tmp_path, capsys):
    msgs, _ = _frames()
    db = load_db(str(DBC))
    st_id = IdMap(db, [1]).frame_id("Status", 1)
    path = tmp_path / "norun.blf"
    with can.BLFWriter(str(path)) as w:
        for m in msgs:
            if m.arbitration_id != st_id:
                w.on_message_received(m)
    assert plot.main([str(path), "-o", str(tmp_path), "--dbc", str(DBC)]) == 0
    out = capsys.readouterr().out
    assert "whole log: no Status frame with Mode Run" in out
    assert "RUN phase" not in out


def test_the_commanded_shape_should_be_drawn_and_measured_beside_the_limited_reference(tmp_path, capsys):
    """Issue 25: the logged reference is the ECU's limited one.  A run whose reference joins the
    commanded sine (250 +- 100 mm, 0.5 Hz) 0.5 s after starting 50 mm below it: assg-plot
    --commanded prints the RMSE of the reference and of the position against the commanded
    shape (numpy's over the same samples), beside the Error RMSE against the limited reference."""
    db = load_db(str(DBC))
    ids = IdMap(db, [1])
    tf, st = db.get_message_by_name("TelemetryFast"), db.get_message_by_name("Status")
    t_run = np.arange(2000) * 1e-3 + 0.0001
    shape = 250.0 + 100.0 * np.sin(2 * np.pi * 0.5 * (t_run - t_run[0]))
    ref = np.where(t_run - t_run[0] < 0.5, 200.0 + (shape - 200.0) * (t_run - t_run[0]) / 0.5, shape)
    ref = np.round(ref, 2)
    err = np.round(0.3 * np.sin(2 * np.pi * 3 * t_run), 3)
    err[err == 0.0] = 0.001
    pos = np.round(ref - err, 2)
    msgs = []
    for k, t in enumerate(t_run):
        msgs.append(can.Message(timestamp=t, arbitration_id=ids.frame_id("TelemetryFast", 1), is_extended_id=False,
                                data=tf.encode({"Reference": ref[k], "Position": pos[k], "Error": err[k],
                                                "MotorCmd": 0.0})))
        if k % 100 == 50:
            msgs.append(can.Message(timestamp=t, arbitration_id=ids.frame_id("Status", 1), is_extended_id=False,
                                    data=st.encode({"Mode": "Run", "Controller": 3, "RefShape": 3, "SensorValid": 1,
                                                    "MasterAlive": 1, "RefLimited": int(k < 500), "Fault": 0,
                                                    "Tick": k})))
    path = tmp_path / "limited.blf"
    with can.BLFWriter(str(path)) as w:
        for m in msgs:
            w.on_message_received(m)
    assert plot.main([str(path), "-o", str(tmp_path), "--dbc", str(DBC), "--commanded", "sine:250:100:0.5"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"against the commanded shape: position ([0-9.]+) mm, reference ([0-9.]+) mm", out)
    assert m, out
    assert float(m.group(2)) == pytest.approx(_rms(ref - shape), rel=1e-3, abs=2e-3)
    assert float(m.group(1)) == pytest.approx(_rms(pos - shape), rel=1e-3, abs=2e-3)
    assert float(m.group(2)) > 5.0  # the limiter's part is not hidden in the Error RMSE
    assert (tmp_path / "limited_tracking.png").stat().st_size > 0
    assert plot.main([str(path), "-o", str(tmp_path), "--dbc", str(DBC), "--commanded", "spiral:1"]) == 2
