"""Every refusal of every CLI is one line on stderr with the documented exit status (docs/tools.md).

Each tool is driven through its refusals: bad values, bad shapes, requests not valid in the mode,
timeouts, bad options, unreadable inputs, buses that do not open.  assg-ctl talks to the fake ECU
(test_can_fakeecu.py) on python-can's in-process virtual bus.  A case passes when the exit status
is the documented one, stderr is exactly one line starting with "<tool>: error:" (or the monitor's
"nothing from node" line) and holds the expected words: no traceback, no argparse usage block.

Exit statuses (docs/tools.md): assg-ctl 0 done, 1 the ECU refused / a request not valid in its mode
/ FAULT, 2 usage or a bad value (also one the tool refuses before sending it), 3 timeout, 4 bus;
assg-log 2 usage, 4 bus; assg-monitor 1 nothing from the node (--once), 2 usage, 4 bus;
assg-plot 1 no run of the node in the log, 2 usage or unreadable input.
"""

from __future__ import annotations

import time

import can
import pytest

from assg_tools.can import ctl, log, monitor, plot
from test_can_fakeecu import DBC, FakeEcu, unique_channel


@pytest.fixture
def fake():
    chan = unique_channel()
    f = FakeEcu(chan)
    f.chan = chan
    yield f
    f.close()


def _bus(chan: str) -> list[str]:
    return ["-i", "virtual", "-c", chan, "--dbc", str(DBC)]


def _one_line(capsys, prog: str, *words: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}"), err   # a subcommand's own errors: "assg-ctl param set: error: ..."
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _exit(fn, argv) -> int:
    """A CLI's exit status, whether it returns it or argparse exits."""
    try:
        return fn(argv)
    except SystemExit as e:
        return int(e.code)


# ---------------------------------------------------------------------------------------- assg-ctl
# (argv after the bus options, exit status, words of the error line)
CTL_VALUES = [
    # item 3 of issue 28: inf ended in cantools' EncodeError traceback
    (["param", "set", "ref.ramp_rate_mm_s", "inf"], 2, ["ref.ramp_rate_mm_s", "inf", "finite"]),
    (["param", "set", "ref.ramp_rate_mm_s", "-inf"], 2, ["finite"]),        # not taken for an option
    (["param", "set", "ref.ramp_rate_mm_s", "-1e39"], 2, ["float32"]),
    (["param", "set", "ref.ramp_rate_mm_s", "nan"], 2, ["finite"]),
    (["param", "set", "ref.ramp_rate_mm_s", "1e39"], 2, ["float32"]),
    (["param", "set", "ref.ramp_rate_mm_s", "3.401e38"], 2, ["ValueReal"]),   # in float32, not in the DBC range
    (["param", "set", "ref.ramp_rate_mm_s", "fast"], 2, ["not a number"]),
    (["param", "set", "can.master_timeout_ms", "1.5"], 2, ["is U32"]),
    (["param", "set", "can.master_timeout_ms", "-1"], 2, ["U32 range"]),
    (["param", "set", "can.master_timeout_ms", "0x100000000"], 2, ["U32 range"]),
    (["param", "set", "no.such", "1"], 2, ["unknown parameter"]),
    (["param", "get", "no.such"], 2, ["unknown parameter"]),
    (["param", "set", "assg.pid.kp", "1e6"], 1, ["rejected by the ECU: Range"]),     # the ECU refused
    # item 4 of issue 28: refused by the tool itself, exit 2 (a bad value), and the rule is in the line
    (["ref", "step", "--level", "500.1"], 2, ["500.1 mm outside the stroke 0..500 mm"]),
    (["ref", "ramp", "--level", "-0.1"], 2, ["outside the stroke 0..500 mm"]),
    (["ref", "hold", "--level", "nan"], 2, ["not finite"]),
    (["ref", "step", "--level", "2000"], 2, ["outside the signal range"]),
    (["ref", "sine", "--level", "3"], 2, ["takes no level"]),
    (["ref", "wobble"], 2, ["wobble"]),
    (["setpoint", "600"], 2, ["outside the stroke 0..500 mm"]),
    (["setpoint", "inf"], 2, ["set-point"]),
    (["select", "LQR"], 2, ["LQR"]),
    (["select", "Keep"], 2, ["needs a controller"]),
    (["run", "--shape", "wobble", "--duration", "0.5"], 2, ["wobble"]),
    (["run", "--shape", "step", "--level", "501", "--duration", "0.5"], 2, ["outside the stroke"]),
]


@pytest.mark.parametrize("argv,code,words", CTL_VALUES, ids=[" ".join(c[0]) for c in CTL_VALUES])
def test_ctl_refuses_bad_values_in_one_line(fake, capsys, argv, code, words):
    assert _exit(ctl.main, _bus(fake.chan) + ["-t", "1.0", *argv]) == code
    _one_line(capsys, "assg-ctl", "error:", *words)


def test_ctl_refuses_requests_not_valid_in_the_mode(fake, capsys):
    base = _bus(fake.chan) + ["-t", "1.0"]
    assert ctl.main(base + ["reset"]) == 1                      # IDLE: reset only in FAULT
    _one_line(capsys, "assg-ctl", "reset is not accepted in IDLE", "only in FAULT")
    fake.set_mode("Run")
    assert ctl.main(base + ["save"]) == 1                       # RUN: no Save
    _one_line(capsys, "assg-ctl", "save is not accepted in RUN")
    fake.set_mode("Fault", 6)
    for cmd in (["enable"], ["disable"], ["run", "--duration", "0.5"]):
        assert ctl.main(base + cmd) == 1
        _one_line(capsys, "assg-ctl", "FAULT", "Following")


def test_ctl_reports_leaving_run_in_one_line(fake, capsys):
    import threading

    def trip():
        fake.wait_for(lambda: fake.mode == "Run", 5.0)
        fake.set_mode("Fault", 6)

    threading.Thread(target=trip, daemon=True).start()
    assert ctl.main(_bus(fake.chan) + ["enable", "--hold", "5"]) == 1
    out_err = capsys.readouterr()
    lines = out_err.err.strip().split("\n")
    # "the ECU left RUN: mode FAULT (fault Following)", or, when the fault comes before RUN is confirmed,
    # "ECU went to FAULT (Following) while waiting for mode RUN"
    assert len(lines) == 1 and "FAULT" in lines[0] and "Following" in lines[0], out_err.err


def test_ctl_timeouts_in_one_line(capsys):
    chan = unique_channel()  # nobody on it
    for cmd, words in ((["status"], ["no Status from node 1"]), (["param", "get", "assg.pid.kp"], ["no ParamResponse"]),
                       (["enable"], ["no Status"]), (["diag"], ["Diagnostics"]),
                       (["ref", "step", "--level", "100"], ["no ParamResponse"])):
        t0 = time.monotonic()
        assert ctl.main(_bus(chan) + ["-t", "0.2", *cmd]) == 3, cmd
        assert time.monotonic() - t0 < 10
        _one_line(capsys, "assg-ctl", "error:", *words)


CTL_USAGE = [
    (["-t", "0", "status"], ["--timeout", "must be > 0"]),
    (["-t", "-1", "status"], ["--timeout"]),
    (["--keepalive-period", "0", "status"], ["--keepalive-period"]),
    (["--node", "0", "status"], ["--node", "not a node id 1..31"]),
    (["--node", "32", "status"], ["not a node id 1..31"]),
    (["enable", "--hold", "-1"], ["--hold"]),
    (["run", "--duration", "inf"], ["--duration"]),
    (["keepalive", "--duration", "x"], ["--duration", "not a number"]),
    (["frobnicate"], ["invalid choice"]),
    ([], ["required"]),
    (["setpoint", "abc"], ["setpoint", "abc"]),
    (["ref", "step", "--level", "abc"], ["--level"]),
]


@pytest.mark.parametrize("argv,words", CTL_USAGE, ids=[" ".join(c[0]) or "(none)" for c in CTL_USAGE])
def test_ctl_usage_errors_in_one_line(capsys, argv, words):
    assert _exit(ctl.main, _bus(unique_channel()) + argv) == 2
    _one_line(capsys, "assg-ctl", "error:", *words)


def test_node_from_the_environment_is_checked(monkeypatch, capsys):
    monkeypatch.setenv("ASSG_NODE", "abc")
    assert _exit(ctl.main, _bus(unique_channel()) + ["status"]) == 2
    _one_line(capsys, "assg-ctl", "error:", "'abc' (from $ASSG_NODE) is not a node id")


def test_ctl_bus_and_dbc_errors(capsys, tmp_path):
    assert ctl.main(["-i", "no_such_interface", "--dbc", str(DBC), "status"]) == 4
    _one_line(capsys, "assg-ctl", "cannot open the CAN bus")
    assert ctl.main(["-i", "virtual", "--bus-arg", "novalue", "--dbc", str(DBC), "status"]) == 4
    _one_line(capsys, "assg-ctl", "cannot open the CAN bus", "KEY=VALUE")
    bad = tmp_path / "bad.dbc"
    bad.write_text("this is not a DBC\n")
    assert ctl.main(["-i", "virtual", "-c", unique_channel(), "--dbc", str(bad), "param", "list"]) == 2
    _one_line(capsys, "assg-ctl", "error:")
    assert ctl.main(["-i", "virtual", "-c", unique_channel(), "--dbc", str(tmp_path / "none.dbc"), "status"]) == 2
    _one_line(capsys, "assg-ctl", "error:")


# ---------------------------------------------------------------------------------------- assg-log
def test_log_refusals(capsys, tmp_path):
    chan = unique_channel()
    cases = [
        ([], 2, ["give a log FILE"]),
        ([str(tmp_path / "x.unknownsuffix")], 2, []),
        ([str(tmp_path / "no" / "such" / "dir" / "x.blf")], 2, []),
        ([str(tmp_path / "x.blf"), "--duration", "-1"], 2, ["--duration"]),
        ([str(tmp_path / "x.blf"), "--frames", "-1"], 2, ["--frames"]),
        ([str(tmp_path / "x.blf"), "--progress", "nan"], 2, ["--progress"]),
        ([str(tmp_path / "x.blf"), "--node", "0"], 2, ["--node"]),
        (["--decoded", str(tmp_path / "d.csv"), "--dbc", str(tmp_path / "none.dbc")], 2, []),
    ]
    for argv, code, words in cases:
        assert _exit(log.main, ["-i", "virtual", "-c", chan, *argv]) == code, argv
        _one_line(capsys, "assg-log", "error:", *words)
    assert log.main(["-i", "no_such_interface", str(tmp_path / "y.blf")]) == 4
    _one_line(capsys, "assg-log", "cannot open the CAN bus")


# ------------------------------------------------------------------------------------ assg-monitor
def test_monitor_refusals(capsys, tmp_path):
    chan = unique_channel()
    for argv, words in ((["--window", "0"], ["--window"]), (["--refresh", "-1"], ["--refresh"]),
                        (["--duration", "x"], ["--duration"]), (["--node", "99"], ["--node"]),
                        (["--dbc", str(tmp_path / "none.dbc")], [])):
        assert _exit(monitor.main, _bus(chan)[:4] + argv) == 2, argv
        _one_line(capsys, "assg-monitor", "error:", *words)
    assert monitor.main(["-i", "no_such_interface", "--dbc", str(DBC), "--once"]) == 4
    _one_line(capsys, "assg-monitor", "cannot open the CAN bus")
    assert monitor.main(_bus(chan) + ["--once", "--window", "0.3"]) == 1  # nothing from node 1
    err = capsys.readouterr().err.strip()
    assert err == "assg-monitor: nothing from node 1 in 0.3 s", err


# --------------------------------------------------------------------------------------- assg-plot
def _node3_log(path) -> None:
    """A BLF of node 3 only: Status in Run and TelemetryFast with Error 0.5 mm."""
    from assg_tools.can.dbc import IdMap, load_db
    db = load_db(str(DBC))
    ids = IdMap(db, [3])
    tf, st = db.get_message_by_name("TelemetryFast"), db.get_message_by_name("Status")
    with can.BLFWriter(str(path)) as w:
        for k in range(500):
            t = 1.0 + k * 1e-3
            w.on_message_received(can.Message(timestamp=t, arbitration_id=ids.frame_id("TelemetryFast", 3),
                                              is_extended_id=False,
                                              data=tf.encode({"Reference": 100.0, "Position": 99.5, "Error": 0.5,
                                                              "MotorCmd": 0.0})))
            if k % 100 == 0:
                w.on_message_received(can.Message(
                    timestamp=t, arbitration_id=ids.frame_id("Status", 3), is_extended_id=False,
                    data=st.encode({"Mode": "Run", "Controller": 3, "RefShape": 3, "SensorValid": 1,
                                    "MasterAlive": 1, "RefLimited": 0, "Fault": 0, "Tick": 1000 + k})))


def test_plot_refusals(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("ASSG_NODE", raising=False)
    junk = tmp_path / "junk.blf"
    junk.write_bytes(b"\x00garbage" * 10)
    n3 = tmp_path / "n3.blf"
    _node3_log(n3)
    cases = [
        ([str(tmp_path / "missing.blf")], 2, ["no such file"]),
        ([str(junk)], 2, ["cannot read"]),
        ([str(n3), "--skip", "-1"], 2, ["--skip"]),
        ([str(n3), "--node", "0"], 2, ["--node"]),
        # item 5 of issue 28: a node-3 log read as node 1 names the node it has
        ([str(n3), "-o", str(tmp_path)], 1, ["no TelemetryFast frames of node 1", "the log has node 3", "--node"]),
    ]
    for argv, code, words in cases:
        assert _exit(plot.main, [*argv, "--dbc", str(DBC)]) == code, argv
        _one_line(capsys, "assg-plot", "error:", *words)


def test_plot_takes_the_node_from_assg_node(capsys, tmp_path, monkeypatch):
    """item 5 of issue 28: assg-plot ignored $ASSG_NODE (the other tools' default node)."""
    n3 = tmp_path / "n3.blf"
    _node3_log(n3)
    monkeypatch.setenv("ASSG_NODE", "3")
    assert plot.main([str(n3), "-o", str(tmp_path), "--dbc", str(DBC)]) == 0
    out = capsys.readouterr().out
    assert "RUN phase 1 of 1" in out and ": 0.5 mm" in out, out


def test_plot_names_the_other_nodes_of_the_log(capsys, tmp_path, monkeypatch):
    """item 5: node 1 idle (Error 0, no RUN) and node 3 running in one log: the node-1 plot says that
    node 3 is in the log too, with a RUN phase, instead of only "0 mm, no Run phase"."""
    from assg_tools.can.dbc import IdMap, load_db
    monkeypatch.delenv("ASSG_NODE", raising=False)
    both = tmp_path / "both.blf"
    _node3_log(both)
    db = load_db(str(DBC))
    ids = IdMap(db, [1])
    tf = db.get_message_by_name("TelemetryFast")
    msgs = list(can.BLFReader(str(both)))
    for k in range(300):
        msgs.append(can.Message(timestamp=1.0 + k * 1e-3, arbitration_id=ids.frame_id("TelemetryFast", 1),
                                is_extended_id=False,
                                data=tf.encode({"Reference": 10.0, "Position": 10.0, "Error": 0.0, "MotorCmd": 0.0})))
    msgs.sort(key=lambda m: m.timestamp)
    with can.BLFWriter(str(both)) as w:
        for m in msgs:
            w.on_message_received(m)
    assert plot.main([str(both), "-o", str(tmp_path), "--dbc", str(DBC)]) == 0
    cap = capsys.readouterr()
    assert "whole log: no Status frame with Mode Run" in cap.out
    assert "node 3 (500 TelemetryFast frames, with Status in Run)" in cap.err, cap.err
