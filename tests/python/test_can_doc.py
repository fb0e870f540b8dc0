"""docs/can.md is generated from the DBC, and the bus load stays within budget."""

from __future__ import annotations

import subprocess
import sys

import pytest

from assg_tools.can import busload, candoc
from assg_tools.can.dbc import ECU, MASTER, PACKAGE_DBC, load_db
from test_can_fakeecu import DBC, ROOT

DOC = ROOT / "docs" / "can.md"


def test_can_md_is_up_to_date():
    want = candoc.render(load_db(str(DBC)), candoc.global_comment(DBC))
    have = DOC.read_text(encoding="utf-8") if DOC.exists() else ""
    assert have == want, ("docs/can.md is stale: regenerate it with\n    " + candoc.COMMAND)


def test_candoc_cli_writes_the_same(tmp_path):
    out = tmp_path / "can.md"
    env_path = str(ROOT / "tools")
    r = subprocess.run([sys.executable, "-m", "assg_tools.can.candoc", str(DBC), "-o", str(out)],
                       env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.read_text(encoding="utf-8") == DOC.read_text(encoding="utf-8")


def test_package_dbc_is_the_firmware_dbc():
    assert PACKAGE_DBC.is_symlink()
    assert PACKAGE_DBC.resolve() == DBC.resolve()


def test_frame_bits_formula():
    # 47 + 8*DLC + floor((34 + 8*DLC - 1)/4)
    assert busload.frame_bits(0) == 47 + 8
    assert busload.frame_bits(1) == 55 + 10
    assert busload.frame_bits(8) == 111 + 24
    assert busload.frame_bits(8, extended=True) == 131 + 29


def test_bus_load_within_budget():
    db = load_db(str(DBC))
    tab = busload.load_table(db, 500_000)
    ecu = tab.percent(ECU)
    assert 0 < ecu <= busload.ECU_BUDGET_PERCENT, f"ECU transmit load {ecu:.2f} % > 30 %"
    assert tab.percent(MASTER) > 0          # the keep-alive
    # hand check: 4 x 135 + 115 bits every 10 ms, Status 135/100 ms, 10 x 135/1 s (Diagnostics pages; the DBC
    # holds their mean spacing in whole ms, 1000/10 -> 100 ms), heartbeat 65/1 s
    assert tab.bits_per_s(ECU) == pytest.approx(100 * (4 * 135 + 115) + 10 * 135 + 135 * 1000 / 100 + 65, rel=1e-12)
    assert tab.bits_per_s(ECU) == pytest.approx(100 * (4 * 135 + 115) + 10 * 135 + 10 * 135 + 65, rel=1e-12)
    fast = busload.load_table(db, 500_000, busload.telemetry_periods(1.0))
    assert fast.percent(ECU) > 100          # documented: 1 ms telemetry does not fit 500 kbit/s


def test_load_meter():
    m = busload.LoadMeter(window=1.0)
    m.t0 = 0.0
    for i in range(100):
        m.add(8, now=0.5 + i * 0.005)
    bps, fps = m.rate(now=1.0)
    assert fps == 100 and bps == 100 * 135
    bps, fps = m.rate(now=2.0)
    assert fps == 0
