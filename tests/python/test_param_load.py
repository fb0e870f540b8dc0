"""`assg-ctl param load FILE [--save]` against the virtual ECU over udp_multicast (issue 21).

The vECU (build/linux/assg_ecu --can udp_multicast:GROUP:PORT --nv FILE) runs on a bus of its own;
the test is the master.  Readiness is the ECU's first Status (no sleeps).  A tuned file is
loaded, every value reads back as in the file and survives a restart after --save; a file the
ECU's checks refuse exits 1 with the ECU's reason (ParamResponse Result, Diagnostics page 8) and
leaves every parameter as it was; a file with a missing key or a value outside its range is
refused before anything is sent.  On the old code `param load` did not exist (argparse: exit 2).
"""
import re
import signal
import subprocess
from pathlib import Path

import can
import pytest

from assg_tools import ini_text
from assg_tools.can import Ecu, ctl

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"

pytestmark = [pytest.mark.needs_build(str(ECU), "fw-linux"), pytest.mark.slow]


def _start(nv: Path, addr) -> subprocess.Popen:
    group, port = addr
    return subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--nv", str(nv)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=10)


def _edit(src: Path, dst: Path, changes: dict[str, dict[str, str]]) -> Path:
    dst.write_text(ini_text.set_keys(src.read_text(), changes))
    return dst


def _ctl(addr, *args: str) -> int:
    group, port = addr
    return ctl.main(["-i", "udp_multicast", "-c", group, "--bus-arg", f"port={port}", "-t", "2", *args])


def _values(m: Ecu, ctl_name: str, path: Path) -> dict[str, float]:
    ini = ini_text.read_ini(path)
    names = [f"{ctl_name}.{s}.{k}" for s, kv in ini.items() for k in kv]
    return {n: m.read_param(n, timeout=5) for n in names if n in m.param_names().values()}


def test_a_tuned_file_is_loaded_read_back_and_saved(tmp_path, mcast_addr, capsys):
    group, port = mcast_addr
    nv = tmp_path / "ecu.nv"
    f = _edit(ROOT / "params" / "ctl_pid.ini", tmp_path / "ctl_pid.ini",
              {"pid": {"kp": "7.25", "ki": "123.5", "i_max_rpm": "80"}, "loop": {"d_ref_weight": "0.5"}})
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
        p = _start(nv, mcast_addr)
        try:
            m.status(timeout=10)                           # ready: the ECU is on the bus
            assert m.read_param("pid.pid.kp", timeout=5) != pytest.approx(7.25)
            assert _ctl(mcast_addr, "param", "load", str(f), "--save") == 0
            out = capsys.readouterr().out
            assert re.search(r"\d+ parameters loaded and read back, saved", out), out
            got = _values(m, "pid", f)
            assert got["pid.pid.kp"] == pytest.approx(7.25, rel=1e-6)
            assert got["pid.pid.ki"] == pytest.approx(123.5, rel=1e-6)
            assert got["pid.pid.i_max_rpm"] == pytest.approx(80.0, rel=1e-6)
            assert got["pid.loop.d_ref_weight"] == pytest.approx(0.5, rel=1e-6)
            m.status(fresh=True, timeout=5)                # the saving tick is over
            m.status(fresh=True, timeout=5)
        finally:
            _stop(p)
        p = _start(nv, mcast_addr)                         # the store brings them back
        try:
            m.status(fresh=True, timeout=10)
            assert m.read_param("pid.pid.kp", timeout=5) == pytest.approx(7.25, rel=1e-6)
            assert m.read_param("pid.loop.d_ref_weight", timeout=5) == pytest.approx(0.5, rel=1e-6)
        finally:
            _stop(p)


def test_a_file_the_ecu_refuses_changes_nothing_and_says_why(tmp_path, mcast_addr, capsys):
    """ASSG (the selected controller) with y_max_mm 300: the sinusoid of the reference page
    (150 .. 350 mm) leaves the window, Envelope; kp 15 (within the adaptation bounds), written before it, is put back."""
    group, port = mcast_addr
    f = _edit(ROOT / "params" / "ctl_assg.ini", tmp_path / "ctl_assg.ini",
              {"loop": {"y_max_mm": "300"}, "pid": {"kp": "15.0"}})
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
        p = _start(tmp_path / "ecu.nv", mcast_addr)
        try:
            m.status(timeout=10)
            before = _values(m, "assg", f)
            assert before["assg.pid.kp"] != pytest.approx(15.0)
            assert _ctl(mcast_addr, "param", "load", str(f)) == 1
            err = capsys.readouterr().err
            assert "refused the file, its parameters are unchanged" in err, err
            assert "assg.loop.y_max_mm" in err and "Envelope" in err, err
            assert "RejectReason Window" in err and "RejectParam assg.loop.y_max_mm" in err, err
            assert _values(m, "assg", f) == before
        finally:
            _stop(p)


def test_a_bad_file_is_refused_before_anything_is_sent(tmp_path, mcast_addr, capsys):
    group, port = mcast_addr
    text = (ROOT / "params" / "ctl_pid.ini").read_text()
    missing = tmp_path / "ctl_pid.ini"
    missing.write_text(re.sub(r"(?m)^kp = .*\n", "", text))
    (tmp_path / "x").mkdir()
    outside = _edit(ROOT / "params" / "ctl_pid.ini", tmp_path / "x" / "ctl_pid.ini", {"pid": {"kp": "-1"}})
    with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
        p = _start(tmp_path / "ecu.nv", mcast_addr)
        try:
            m.status(timeout=10)
            kp = m.read_param("pid.pid.kp", timeout=5)
            assert _ctl(mcast_addr, "param", "load", str(missing)) == 2
            assert "must give pid.kp" in capsys.readouterr().err
            assert _ctl(mcast_addr, "param", "load", str(outside)) == 2
            err = capsys.readouterr().err
            assert "[pid] kp = -1: outside its range" in err, err
            assert _ctl(mcast_addr, "param", "load", str(ROOT / "params" / "eha_default.ini")) == 2
            assert "not a controller file" in capsys.readouterr().err
            assert m.read_param("pid.pid.kp", timeout=5) == kp
        finally:
            _stop(p)
