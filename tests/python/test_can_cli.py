"""The CLIs (assg-ctl, assg-log, assg-monitor, assg-plot), run in-process on the
virtual bus with the fake ECU, and the on_error path."""

from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
import threading
import time

import can
import pytest

from assg_tools.can import ctl, log, monitor, plot
from assg_tools.can.busopt import resolve
from assg_tools.can.decode import DecodedCsvWriter, ErrorCounter, FrameDecoder
from assg_tools.can.dbc import load_db
from test_can_fakeecu import DBC, ROOT, FakeEcu, unique_channel


def bus_args(chan, node=1):
    return ["-i", "virtual", "-c", chan, "--node", str(node), "--dbc", str(DBC)]


@pytest.fixture
def fake():
    chan = unique_channel()
    f = FakeEcu(chan)
    f.chan = chan
    yield f
    f.close()


def run_ctl(chan, *argv, timeout="0.5"):
    return ctl.main(bus_args(chan) + ["-t", timeout, *argv])


# ------------------------------------------------------------------ assg-ctl
def test_ctl_status_and_params(fake, capsys):
    assert run_ctl(fake.chan, "status", "--json") == 0
    assert '"mode": "Idle"' in capsys.readouterr().out
    assert run_ctl(fake.chan, "param", "set", "assg.pid.kp", "3.5") == 0
    assert "assg.pid.kp = 3.5" in capsys.readouterr().out
    assert fake.param("assg.pid.kp") == 3.5
    assert run_ctl(fake.chan, "param", "get", "assg.pid.kp", "can.master_timeout_ms") == 0
    out = capsys.readouterr().out
    assert "assg.pid.kp = 3.5  (Real, id 73)" in out and "can.master_timeout_ms = 500  (U32" in out
    assert run_ctl(fake.chan, "param", "set", "can.master_timeout_ms", "0x3e8") == 0
    assert fake.param("can.master_timeout_ms") == 1000
    # each run is a new session: only its priming frames may be refused (at most 2 per type)
    assert {r for _, r in fake.rejects} <= {"counter"} and len(fake.rejects) <= 2 * 3


def test_ctl_param_rejected_exit_1(fake, capsys):
    assert run_ctl(fake.chan, "param", "set", "assg.pid.kp", "1e6") == ctl.EXIT_REJECTED
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "rejected by the ECU: Range" in err and err.startswith("assg-ctl: error:")


def test_ctl_usage_errors(fake, capsys):
    assert run_ctl(fake.chan, "param", "get", "no.such") == ctl.EXIT_USAGE
    assert "unknown parameter 'no.such'" in capsys.readouterr().err
    assert run_ctl(fake.chan, "param", "set", "can.master_timeout_ms", "1.5") == ctl.EXIT_USAGE
    assert "is U32" in capsys.readouterr().err
    assert run_ctl(fake.chan, "ref", "sine", "--level", "3") == ctl.EXIT_USAGE
    with pytest.raises(SystemExit) as ei:
        ctl.main(["nonsense"])
    assert ei.value.code == 2


def test_ctl_timeout_exit_3_without_ecu(capsys):
    t0 = time.monotonic()
    assert run_ctl(unique_channel(), "status", timeout="0.2") == ctl.EXIT_TIMEOUT
    assert "no Status from node 1" in capsys.readouterr().err
    assert run_ctl(unique_channel(), "param", "get", "assg.pid.kp", timeout="0.1") == ctl.EXIT_TIMEOUT
    assert "no ParamResponse" in capsys.readouterr().err
    assert time.monotonic() - t0 < 3


def test_ctl_param_list_needs_no_bus(capsys):
    assert ctl.main(["--dbc", str(DBC), "param", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    # the 118 ids of the paper's four controllers keep their numbers (the protocol); issue 20's controllers
    # and ASSG's adaptive-law keys follow them (207), then issue 21's chirp (ref.ident_*, 212 in all)
    assert len(out) == 212 and out[73].split() == ["73", "assg.pid.kp"]
    assert out[117].split() == ["117", "can.diag_ms"] and out[206].split() == ["206", "smithpid.smith.delay_periods"]
    assert out[211].split() == ["211", "ref.ident_duration_s"]


def test_ctl_modes(fake, capsys):
    assert run_ctl(fake.chan, "reset") == ctl.EXIT_REJECTED
    assert "only in FAULT" in capsys.readouterr().err
    assert run_ctl(fake.chan, "select", "smcpid") == 0
    assert fake.controller == 2
    assert run_ctl(fake.chan, "ref", "step", "--level", "300") == 0
    assert "starts when RUN starts" in capsys.readouterr().out
    assert fake.pending_shape == 1 and fake.reference == 300.0
    assert run_ctl(fake.chan, "save") == 0
    assert fake.wait_for(lambda: fake.saves == 1)
    fake.set_mode("Fault", 6)
    assert run_ctl(fake.chan, "enable") == ctl.EXIT_REJECTED
    assert "FAULT (fault Following)" in capsys.readouterr().err
    assert run_ctl(fake.chan, "reset") == 0
    assert fake.wait_for(lambda: fake.mode == "Idle")


def test_ctl_run(fake, capsys):
    # without keep-alives the fake faults 0.4 s into the 1.5 s run; with them (every 0.1 s) it
    # does not, with 0.3 s of slack for a thread that a loaded machine schedules late
    fake.master_timeout = 0.4
    assert run_ctl(fake.chan, "run", "--shape", "sine", "--controller", "PID", "--duration", "1.5") == 0
    cap = capsys.readouterr()
    assert "mode Idle" in cap.out                     # disabled at the end
    assert "RUN with PID, reference Sine" in cap.err
    assert fake.ref_shape == 3 and fake.controller == 0 and fake.mode == "Idle"
    assert fake.rejects == []                         # a first session: nothing refused
    kinds = [n for n, _ in fake.accepted]
    assert kinds.count("Command") >= 10               # keep-alives


def test_ctl_run_reports_fault(fake, capsys):
    err = []

    def trip():
        # readiness, not a sleep: the fault comes once assg-ctl has seen RUN (its "RUN with" line)
        end = time.monotonic() + 10.0
        while not any("RUN with" in e for e in err) and time.monotonic() < end:
            err.append(capsys.readouterr().err)
            time.sleep(0.005)  # the poll interval
        fake.set_mode("Fault", 6)

    threading.Thread(target=trip, daemon=True).start()
    assert run_ctl(fake.chan, "run", "--shape", "hold", "--duration", "3") == ctl.EXIT_REJECTED
    err.append(capsys.readouterr().err)
    assert any("RUN with" in e for e in err)
    assert "left RUN: mode FAULT (fault Following)" in "".join(err)


def test_ctl_bus_error_exit_4(capsys):
    assert ctl.main(["-i", "no_such_interface", "--dbc", str(DBC), "status"]) == ctl.EXIT_BUS
    assert "cannot open the CAN bus" in capsys.readouterr().err


def test_default_interface_is_socketcan_vcan0(monkeypatch, tmp_path):
    monkeypatch.delenv("CAN_INTERFACE", raising=False)
    monkeypatch.delenv("CAN_CHANNEL", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(can, "rc", {})
    assert resolve(None, None) == ("socketcan", "vcan0")
    assert resolve("virtual", None) == ("virtual", None)
    monkeypatch.setenv("CAN_INTERFACE", "udp_multicast")
    assert resolve(None, None) == (None, None)     # python-can's config decides
    monkeypatch.delenv("CAN_INTERFACE")
    (tmp_path / ".canrc").write_text("[default]\ninterface = virtual\nchannel = abc\n")
    assert resolve(None, None) == (None, None)


# ------------------------------------------------------------------ assg-log
def test_log_each_format_reads_back(fake, tmp_path, capsys):
    outs = [tmp_path / f"run{s}" for s in (".blf", ".asc", ".log", ".csv")]
    dec = tmp_path / "decoded.csv"
    rc = log.main(bus_args(fake.chan) + [*map(str, outs), "--decoded", str(dec), "--duration", "0.6",
                                          "--progress", "0.2"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "frames/s" in err and "TelemetryFast" in err and "0 receive errors" in err
    for p in outs:
        with can.LogReader(str(p)) as r:
            msgs = list(r)
        ids = {m.arbitration_id for m in msgs}
        assert {0x181, 0x241, 0x261} <= ids, p
        assert all(not m.is_extended_id for m in msgs if m.arbitration_id == 0x181), p
        t, e = plot.load_run(str(p), 1, str(DBC)).series("error")   # assg-plot reads each format
        assert t.size > 0 and e[0] == pytest.approx(0.05), p
    rows = list(csv.DictReader(dec.open()))
    tf = [r for r in rows if r["message"] == "TelemetryFast"]
    assert tf and float(tf[0]["TelemetryFast.Error"]) == pytest.approx(0.05)
    st = [r for r in rows if r["message"] == "Status"]
    assert st[0]["Status.Mode"] == "Idle" and st[0]["node"] == "1"


def test_decoded_csv_marks_e2e(tmp_path):
    db = load_db(str(DBC))
    from assg_tools.can import Ecu

    with can.Bus(interface="virtual", channel=unique_channel()) as bus, Ecu(bus, dbc=db) as ecu:
        good = [ecu.encode("Command", c, Request=0, Controller=15) for c in (0, 1, 1, 9)]
    bad = can.Message(arbitration_id=0x101, data=bytes(4), is_extended_id=False)
    w = DecodedCsvWriter(str(tmp_path / "d.csv"), db)
    for m in good + [bad]:
        w.on_message_received(m)
    w.stop()
    rows = list(csv.DictReader((tmp_path / "d.csv").open()))
    assert [r["e2e"] for r in rows] == ["ok", "ok", "repeated", "stale", "crc"]
    assert rows[0]["Command.Controller"] == "Keep"
    d = FrameDecoder(db).decode(can.Message(arbitration_id=0x183, data=bytes(8), is_extended_id=False))
    assert d.name == "TelemetryFast" and d.node == 3


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_on_error_keeps_the_notifier_alive():
    """A listener with on_error keeps a Notifier thread alive through a receive
    error (python-can 4.6.1 ends it otherwise)."""

    class FlakyBus(can.BusABC):
        def __init__(self):
            super().__init__(channel="flaky")
            self.n = 0

        def send(self, msg, timeout=None):
            pass

        def _recv_internal(self, timeout):
            self.n += 1
            if self.n == 2:
                raise can.CanOperationError("could not unpack received message")
            time.sleep(0.002)  # the bus's pace (one frame per 2 ms), not a synchronisation
            return can.Message(arbitration_id=0x181, data=bytes(8), is_extended_id=False), False

    def until(pred, timeout=10.0):  # readiness: the notifier thread's counters, polled
        end = time.monotonic() + timeout
        while not pred() and time.monotonic() < end:
            time.sleep(0.005)
        return pred()

    got = []
    errors = ErrorCounter()
    bus = FlakyBus()
    n = can.Notifier(bus, [got.append, errors], timeout=0.05)
    assert until(lambda: errors.errors == 1 and len(got) > 5)  # frames after the error: still alive
    n.stop()
    bus.shutdown()
    assert errors.errors == 1 and len(got) > 5
    # without on_error the thread dies at the first error
    bus = FlakyBus()
    got2 = []
    n = can.Notifier(bus, [got2.append], timeout=0.05)
    assert until(lambda: n.exception is not None)  # the thread ended on the error
    n.stop()
    bus.shutdown()
    assert len(got2) == 1 and isinstance(n.exception, can.CanOperationError)


def test_error_counter_gives_up_on_a_dead_bus():
    e = ErrorCounter(limit=3)
    for _ in range(2):
        e.on_error(OSError("gone"))
    with pytest.raises(OSError):
        e.on_error(OSError("gone"))
    assert e.fatal is not None


def _udp_ok(group: str, port: int) -> bool:
    try:
        b = can.Bus(interface="udp_multicast", channel=group, port=port)
    except Exception:
        return False
    b.shutdown()
    return True


def test_log_survives_malformed_udp_datagram(tmp_path):
    """assg-log on udp_multicast: a garbage datagram is counted, the recording goes on."""
    group, port = "239.74.163.77", 43000 + os.getpid() % 1000
    if not _udp_ok(group, port):
        pytest.fail(f"cannot open a udp_multicast bus on {group}:{port} (no IPv4 multicast route? "
                    "`ip route add 224.0.0.0/4 dev lo`): this test needs it", pytrace=False)
    out = tmp_path / "u.log"
    proc = subprocess.Popen([sys.executable, "-m", "assg_tools.can.log", "-i", "udp_multicast", "-c", group,
                             "--bus-arg", f"port={port}", "--dbc", str(DBC), str(out), "--frames", "3",
                             "--duration", "15"],
                            env={**os.environ, "PYTHONPATH": str(ROOT / "tools")}, stderr=subprocess.PIPE,
                            text=True)
    try:
        tx = can.Bus(interface="udp_multicast", channel=group, port=port)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        end = time.monotonic() + 15
        while proc.poll() is None and time.monotonic() < end:  # until the logger has 3 good frames
            s.sendto(b"\x00garbage", (group, port))
            tx.send(can.Message(arbitration_id=0x241, data=bytes(8), is_extended_id=False))
            time.sleep(0.05)  # the sender's pace; what the loop waits for is the logger's exit
        s.close()
        tx.shutdown()
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "receive error (counted, recording goes on)" in err
    n_err = int(err.rsplit(";", 1)[1].split()[0])
    assert n_err >= 1
    with can.LogReader(str(out)) as r:
        ids = [m.arbitration_id for m in r]
    assert ids.count(0x241) >= 3


# -------------------------------------------------------------- assg-monitor
def test_monitor_once(fake, capsys):
    assert monitor.main(bus_args(fake.chan) + ["--once", "--window", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "IDLE" in out and "controller ASSG" in out
    assert "error +0.050 mm" in out
    assert "Bus load" in out and "% of 500 kbit/s" in out
    assert "Rejected   length 0  crc 0" in out
    assert "ECU rx     dropped before read 0  errors 0  link not measured\n" in out


def test_monitor_duration_and_loss(fake, capsys):
    assert monitor.main(bus_args(fake.chan) + ["--duration", "0.5", "--refresh", "0.2", "--plain"]) == 0
    out = capsys.readouterr().out
    assert out.count("assg-monitor  node 1") >= 2
    assert "loss 0.0 %" in out.split("\n\n")[-2]


def test_monitor_shows_the_frames_the_ecu_lost_before_reading_them(fake, capsys):
    fake.rx_dropped = 518  # Diagnostics page 4 RxDropped: the ECU's kernel dropped 518 frames
    assert monitor.main(bus_args(fake.chan) + ["--once", "--window", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "ECU rx     dropped before read 518  errors 0  link not measured  LOST FRAMES" in out


def test_monitor_and_diag_show_the_controller_counters_errors_and_the_clock_fallback(fake, capsys):
    # Diagnostics page 5: an error-passive controller that went bus-off twice, on the fallback clock
    fake.link5 = dict(Tec=130, Rec=7, BusOffs=2, TxDropped=12, ErrCountsValid=1, ClockSource=1, ClockFail=1)
    # page 6: the error events behind it
    fake.link6 = dict(TxErrors=40, BusErrors=9, WarningEntries=3, PassiveEntries=2, LastErrorCode=6, ErrDetailValid=1)
    assert monitor.main(bus_args(fake.chan) + ["--once", "--window", "0.5"]) == 0
    out = capsys.readouterr().out
    assert ("ECU link   tec 130  rec 7  bus-offs 2  tx dropped 12  clock FALLBACK (internal oscillator, "
            "full speed): crystal did not start") in out
    assert "ECU errors tx errors 40  bus errors 9 (last CRC)  warning entries 3  passive entries 2" in out
    assert run_ctl(fake.chan, "diag", "--json", timeout="2") == 0
    d = json.loads(capsys.readouterr().out)
    assert {k: d[k] for k in fake.link5} == fake.link5
    assert {k: d[k] for k in fake.link6} == fake.link6


def test_monitor_and_diag_show_a_store_that_lost_pages_and_the_reset_cause(fake, capsys):
    # Diagnostics page 9: pages 3 and 5 on their defaults after a watchdog reset, the store's counters
    fake.store9 = dict(StoreFailedPages=0b101000, StoreIoErrors=1, StoreCrcErrors=1, StoreForeign=0, StoreInvalid=0,
                       StoreBadRecords=2, StoreFlashErrors=1, ResetCause=1, StoreStatsValid=1, SaveIoErrors=0)
    assert monitor.main(bus_args(fake.chan) + ["--once", "--window", "0.5"]) == 0
    out = capsys.readouterr().out
    assert ("ECU store  pages on defaults 3,5 (read errors 1, crc 1, foreign 0, invalid 0)  bad records 2  "
            "flash errors 1  last save failed 0  reset Watchdog  SAVED PARAMETERS LOST") in out
    assert run_ctl(fake.chan, "diag", "--json", timeout="2") == 0
    d = json.loads(capsys.readouterr().out)
    assert {k: d[k] for k in fake.store9} == fake.store9


def test_monitor_once_nothing_exit_1(capsys):
    assert monitor.main(bus_args(unique_channel()) + ["--once", "--window", "0.1"]) == 1


# ----------------------------------------------------------------- assg-plot
def _record(fake, tmp_path, name):
    path = tmp_path / name
    dec = tmp_path / "dec.csv"
    assert log.main(bus_args(fake.chan) + [str(path), "--decoded", str(dec), "--duration", "0.4", "-q"]) == 0
    return path, dec


def test_plot_from_log_and_decoded_csv(fake, tmp_path, capsys):
    path, dec = _record(fake, tmp_path, "run.blf")
    capsys.readouterr()
    for src in (path, dec):
        outdir = tmp_path / ("p_" + src.suffix[1:])
        assert plot.main([str(src), "-o", str(outdir), "--dbc", str(DBC)]) == 0
        out = capsys.readouterr().out
        assert "tracking RMSE (Error signal" in out and ": 0.05 mm" in out
        for part in ("tracking", "error", "gains", "motor"):
            png = outdir / f"{src.name.split('.')[0]}_{part}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_no_telemetry_exit_1(tmp_path, capsys):
    p = tmp_path / "empty.asc"
    with can.Logger(str(p)) as w:
        w.on_message_received(can.Message(arbitration_id=0x241, data=bytes(8), is_extended_id=False))
    assert plot.main([str(p), "--dbc", str(DBC)]) == 1
    assert "no TelemetryFast" in capsys.readouterr().err
