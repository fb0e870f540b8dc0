"""What docs/firmware_reference.md says of reference parameter changes holds on the virtual ECU.

"reference changes (every ref.* parameter, the ramp's rate ...) apply when the next shape starts, so a
ramp running in RUN keeps the rate it started with" and "ref.v_max_mm_s = 0 means no speed limit"
(issue 28, item 5: the guide said "ramp changes apply at once", and v_max 0 was documented only in
ecu_ref.h).  The slopes are measured from TelemetryFast.Reference (every tick) of a real-time
build/linux/assg_ecu on a group of its own.
"""
from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from assg_tools.can import Ecu

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"

pytestmark = [pytest.mark.needs_build(str(ECU), "fw-linux"), pytest.mark.slow]


@pytest.fixture
def vecu(mcast_addr):
    group, port = mcast_addr
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}:{port}", "--set", "can.telem_fast_ms=1",
                          "--freeze-idle"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        with Ecu.open("udp_multicast", group, node=1, timeout=5, bus_kwargs={"port": port}) as m:
            m.status(timeout=10)  # the vECU is up
            yield m
    finally:
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=10)


def _slope(m: Ecu, seconds: float) -> float:
    """Reference slope [mm/s] over the next `seconds` of ECU time: TelemetryFast comes every 1 ms tick,
    so the k-th frame is at k ms (least squares; wall-clock stamps would add the host's jitter)."""
    q = m.subscribe(["TelemetryFast"])
    try:
        r = [q.get(timeout=2).signals["Reference"] for _ in range(int(seconds * 1000))]
    finally:
        m.unsubscribe(q)
    return float(np.polyfit(np.arange(len(r)) * 1e-3, np.asarray(r), 1)[0])


def _settle(m: Ecu, level: float) -> None:
    """Wait until the reference has reached `level` (the limiter's move is over)."""
    q = m.subscribe(["TelemetryFast"])
    try:
        for _ in range(5000):
            if abs(q.get(timeout=2).signals["Reference"] - level) < 1e-3:
                return
    finally:
        m.unsubscribe(q)
    raise AssertionError(f"the reference did not reach {level} mm in 5 s")


def test_a_running_ramp_keeps_its_rate_and_v_max_0_is_no_limit(vecu):
    m = vecu
    m.write_param("ref.ramp_rate_mm_s", 20.0)
    with m.keepalive():
        m.set_reference("hold", 100.0)
        m.enable()
        _settle(m, 100.0)
        m.set_reference("ramp", 300.0)                    # 20 mm/s: 10 s to go
        _slope(m, 0.1)                                    # (a_max accelerates it first)
        r1 = _slope(m, 0.4)
        assert m.write_param("ref.ramp_rate_mm_s", 200.0) == 200.0   # acknowledged in RUN ...
        r2 = _slope(m, 0.8)                               # ... and the running ramp keeps 20 mm/s
        m.set_reference("ramp", 400.0)                    # the next shape takes 200 mm/s
        _slope(m, 0.5)                                    # (a_max accelerates it first)
        r3 = _slope(m, 0.2)
        # v_max 0 with a_max 0: no limit, a 100 mm step is taken in one tick (1 ms)
        _settle(m, 400.0)
        m.write_param("ref.a_max_mm_s2", 0.0)
        m.write_param("ref.v_max_mm_s", 0.0)
        q = m.subscribe(["TelemetryFast"])
        m.set_reference("step", 300.0, confirm=False)
        seen = [q.get(timeout=2).signals["Reference"] for _ in range(300)]
        m.unsubscribe(q)
        m.disable()
    between = [x for x in seen if 300.0 < x < 400.0]
    print(f"slopes: {r1:.2f}, after the write {r2:.2f}, next ramp {r3:.2f} mm/s; the 100 mm step: "
          f"{len(between)} values between 300 and 400 mm")
    assert r1 == pytest.approx(20.0, rel=0.1)
    assert r2 == pytest.approx(20.0, rel=0.1)
    assert r3 == pytest.approx(200.0, rel=0.1)
    # no limit: 400 mm, then 300 mm in the next tick (v_max 1000 mm/s would take 100 ticks of 1 mm)
    assert seen[-1] == 300.0 and between == [], seen[:5]
