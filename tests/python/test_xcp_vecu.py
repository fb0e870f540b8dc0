"""pyxcp, an XCP master from outside this project, against the virtual ECU's XCP slave.

`build/linux/assg_ecu --can udp_multicast:GROUP:PORT` runs on a bus of its own (a random
group and port).  The test is two masters on it: our protocol's (assg_tools.can.Ecu, for the
readiness signal, the Status and telemetry frames and the parameter values), and pyxcp 0.29.20
(pinned in requirements.txt) on a second python-can bus on the same group, with the XCP ids of
node 1 (0x2A1 master -> slave, 0x2C1 slave -> master; firmware/can/assg.dbc).

The address map is the one firmware/app/ecu_xcp.h and docs/xcp.md describe, written out here
as the test's specification: calibration object = parameter id at 0x00010000 + 4 id (binary32,
or uint32 for the integer parameters), measurement i at 0x00020000 + 4 i.  Error codes: ASAM
MCD-1 XCP, as pyxcp's XcpError names them (ERR_WRITE_PROTECTED 0x23, ERR_ACCESS_DENIED 0x24,
ERR_OUT_OF_RANGE 0x22).
"""
from __future__ import annotations

import signal
import struct
import subprocess
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import can
import pytest

from assg_tools.can import Ecu

import pyxcp.master as pyxcp_master
from pyxcp.config import create_application_from_config
from pyxcp.types import XcpResponseError

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"

CAL = 0x00010000
MEAS = 0x00020000
# the measurement list of ecu_xcp.h, in address order
MEASUREMENTS = ["Reference", "Position", "Error", "MotorCmd", "Kp", "Ki", "Kd", "Sliding", "Delta",
                "Prediction", "Mode", "Fault", "Controller", "RefShape", "SensorValid", "Tick", "Overruns"]
U32_MEAS = {"Mode", "Fault", "Controller", "RefShape", "SensorValid", "Tick", "Overruns"}

pytestmark = [pytest.mark.needs_build(str(ECU), "fw-linux")]


def _start(addr, *extra: str) -> subprocess.Popen:
    group, port = addr
    return subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", *extra],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(p: subprocess.Popen) -> str:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=15)
    return err


@contextmanager
def _xcp(addr) -> Iterator[object]:
    """A connected pyxcp master of node 1 on its own python-can bus."""
    group, port = addr
    bus = can.Bus(interface="udp_multicast", channel=group, port=port)
    app = create_application_from_config({
        "Transport": {"CAN": {"can_id_master": 0x2A1, "can_id_slave": 0x2C1, "can_id_broadcast": 0x2A0}},
        "General": {"disable_error_handling": True},
    })
    app.transport.layer = "CAN"
    x = pyxcp_master.Master("CAN", config=app, transport_layer_interface=bus)
    try:
        with x:
            yield x
    finally:
        bus.shutdown()


def _code(exc: XcpResponseError) -> str:
    return str(exc.get_error_code())


def _f32(b: bytes) -> float:
    return struct.unpack("<f", b)[0]


def _meas(x, name: str) -> float | int:
    raw = x.shortUpload(4, MEAS + 4 * MEASUREMENTS.index(name))
    return struct.unpack("<I", raw)[0] if name in U32_MEAS else _f32(raw)


def _write(x, addr: int, raw: bytes) -> None:
    x.setMta(addr)
    x.download(raw)


def test_pyxcp_reads_everything_and_calibrates_a_gain(mcast_addr):
    group, port = mcast_addr
    p = _start(mcast_addr)
    try:
        with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
            m.status(timeout=15)  # the readiness signal: the ECU is on the bus
            with _xcp(mcast_addr) as x:
                res = x.connect()
                assert res.resource.calpag
                assert (res.maxCto, res.maxDto) == (8, 8)
                assert str(res.commModeBasic.byteOrder) == "INTEL"
                assert x.identifier(1) == "assg_ecu"

                # every calibration object reads as our protocol's ParamResponse gives the parameter
                names = m.param_names()
                assert len(names) > 100
                for pid, name in sorted(names.items()):
                    raw = x.shortUpload(4, CAL + 4 * pid)
                    want = m.read_param(pid, timeout=5)
                    got = struct.unpack("<I", raw)[0] if m.param_kind(pid) == "U32" else _f32(raw)
                    assert got == want, name
                # one past the last parameter is no object
                with pytest.raises(XcpResponseError) as e:
                    x.shortUpload(4, CAL + 4 * len(names))
                assert _code(e.value) == "ERR_ACCESS_DENIED"

                # every measurement, against the frames of the same ticks
                st = m.status(fresh=True, timeout=5)
                vals = {n: _meas(x, n) for n in MEASUREMENTS}
                assert vals["Tick"] >= st.tick
                assert m.status(fresh=True, timeout=5).tick > st.tick
                assert _meas(x, "Tick") > vals["Tick"]
                assert vals["Mode"] == 1 and st.mode == "Idle"
                assert vals["SensorValid"] == 1 and vals["Fault"] == 0
                fast = m.telemetry.wait("TelemetryFast", timeout=5).signals
                assert abs(vals["Position"] - fast["Position"]) < 0.5
                assert abs(vals["Reference"] - fast["Reference"]) < 0.5  # IDLE: it tracks the position

                # calibration: PID by task.controller (a uint32 object), its kp by a binary32 one;
                # the telemetry shows both
                pid_ctl, pid_kp = m.param_id("task.controller"), m.param_id("pid.pid.kp")
                _write(x, CAL + 4 * pid_ctl, struct.pack("<I", 0))
                assert m.wait_status(lambda s: s.controller == "PID", timeout=5).controller == "PID"
                assert _meas(x, "Controller") == 0
                _write(x, CAL + 4 * pid_kp, struct.pack("<f", 12.5))
                assert m.read_param("pid.pid.kp", timeout=5) == 12.5
                with m.keepalive():
                    m.enable(timeout=5)
                    gains = m.telemetry.wait("ControlGains", timeout=5)
                    gains = m.telemetry.wait("ControlGains", timeout=5).signals  # one of a RUN step
                    assert gains["Kp"] == 12.5
                    assert _meas(x, "Kp") == 12.5
                    m.disable(timeout=5)

                # refusals: the right code, nothing changed
                with pytest.raises(XcpResponseError) as e:
                    _write(x, CAL + 4 * pid_kp, struct.pack("<f", -1.0))
                assert _code(e.value) == "ERR_OUT_OF_RANGE"
                with pytest.raises(XcpResponseError) as e:
                    _write(x, MEAS + 4 * MEASUREMENTS.index("Position"), struct.pack("<f", 1.0))
                assert _code(e.value) == "ERR_WRITE_PROTECTED"
                for addr in (0, CAL - 4, CAL + 4 * pid_kp + 1, CAL + 4 * len(names), 0x10000000):
                    with pytest.raises(XcpResponseError) as e:
                        _write(x, addr, struct.pack("<f", 1.0))
                    assert _code(e.value) == "ERR_ACCESS_DENIED", hex(addr)
                assert m.read_param("pid.pid.kp", timeout=5) == 12.5
                x.disconnect()
    finally:
        err = _stop(p)
    assert p.returncode == 0, err


def test_calibration_switched_off_write_protects_the_parameters(mcast_addr):
    group, port = mcast_addr
    p = _start(mcast_addr, "--xcp-cal", "off")
    try:
        with can.Bus(interface="udp_multicast", channel=group, port=port) as bus, Ecu(bus, node=1) as m:
            m.status(timeout=15)
            kp0 = m.read_param("pid.pid.kp", timeout=5)
            with _xcp(mcast_addr) as x:
                res = x.connect()
                assert not res.resource.calpag
                pid_kp = m.param_id("pid.pid.kp")
                assert _f32(x.shortUpload(4, CAL + 4 * pid_kp)) == kp0  # reading still works
                with pytest.raises(XcpResponseError) as e:
                    _write(x, CAL + 4 * pid_kp, struct.pack("<f", kp0 + 1.0))
                assert _code(e.value) == "ERR_WRITE_PROTECTED"
                x.disconnect()
            assert m.read_param("pid.pid.kp", timeout=5) == kp0
    finally:
        err = _stop(p)
    assert p.returncode == 0, err


def test_a_bad_xcp_cal_option_is_refused():
    r = subprocess.run([str(ECU), "--can", "udp_multicast:239.75.1.1:40001", "--xcp-cal", "maybe"],
                       cwd=ROOT, capture_output=True, text=True, timeout=15)
    assert r.returncode == 2
    assert "--xcp-cal maybe: expected on or off" in r.stderr
