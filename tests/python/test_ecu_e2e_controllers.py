"""The four controllers beyond the paper (issue 20) on the virtual ECU, end to end over python-can's
udp_multicast bus: `assg-ctl run --controller NAME` selects each by its DBC name, runs the paper's
sinusoid for 10 s and disables; `assg-log` records the bus meanwhile.

The reference for the tracking is the firmware itself without the bus: the same `assg_ecu` binary
running the same scenario offline (`--accel 0`, the scenario driver enables RUN, no CAN, not real
time) for as many ticks as the CAN run had in RUN.  (The SIL's runner does not know these four yet:
it is another branch's part of issue 20; `test_ecu_e2e.py` compares the paper's four with the SIL.)
What differs between the two runs: the ticks idled before the master's Enable shift the sensor
noise sequence (the plant is held, --freeze-idle), as in test_ecu_e2e.py, where the same shift
gives ratios of 1.0007 to 1.012 against the SIL.

Checked per controller: the run ends without a fault, Status.Controller in the decoded log names the
controller (the tools decode the new names from the DBC), the log's RMSE over the run matches the
ECU's own within SELF_TOL, and the ECU's own RMSE matches the offline run's within RMSE_TOL.
"""
import json
import signal
import subprocess
import sys
from pathlib import Path

import csv
import pytest

from test_ecu_e2e import ctl, run_rmse_from_log, wait_ecu_ready, wait_logger_ready

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"
BIN = Path(sys.executable).parent
# the noise shift of the idle ticks (see the module's text); measured ratios 0.9999 (smithpid) to
# 1.0003 (pid_ff); a wrong controller differs by 10 % (pid_ff 0.49 mm, smithpid = pid 0.55 mm) or more
RMSE_TOL = 0.01
SELF_TOL = 0.02   # as test_ecu_e2e.py
NEW = {"pid_ff": "PID_FF", "assg_ff": "ASSG_FF", "adrc": "ADRC", "smithpid": "SMITHPID"}

pytestmark = [pytest.mark.needs_build(ECU, "fw-linux"), pytest.mark.needs_build(BIN / "assg-ctl", "venv")]


def sine10(tmp_path: Path) -> Path:
    src = (ROOT / "scenarios" / "sine.ini").read_text()
    assert "duration_s = 20" in src
    scn = tmp_path / "sine10.ini"
    scn.write_text(src.replace("duration_s = 20", "duration_s = 10"))
    return scn


def offline(scn: Path, name: str, seconds: float) -> dict:
    """The same firmware and plant without the bus, as fast as it runs."""
    r = subprocess.run([str(ECU), "--scenario", str(scn), "--controller", name, "--duration", f"{seconds:.3f}",
                        "--accel", "0", "--metrics"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow  # a 10 s run in real time per controller
@pytest.mark.parametrize("name", sorted(NEW))
def test_a_new_controller_run_over_can_should_match_the_firmware_offline(name, mcast_addr, tmp_path):
    group = mcast_addr[0]
    scn = sine10(tmp_path)
    ecu = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}", "--scenario", str(scn),
                            "--set", "can.telem_fast_ms=1", "--metrics", "--freeze-idle"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_ecu_ready(group)
        # 20 s: the 10 s run starts after assg-ctl has started, selected and enabled (seconds on a busy machine)
        log = subprocess.Popen([str(BIN / "assg-log"), "-i", "udp_multicast", "-c", group, "--duration", "20",
                                "--progress", "0.2", str(tmp_path / "run.blf"), "--decoded", str(tmp_path / "run.csv")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_logger_ready(log)
        r = ctl(group, "run", "--shape", "sine", "--controller", name, "--duration", "10", "--quiet")
        assert r.returncode == 0, r.stderr
        _, err = log.communicate(timeout=30)
        assert log.returncode == 0, err
        assert "dropped by the kernel" not in err, err
    finally:
        if ecu.poll() is None:
            ecu.send_signal(signal.SIGTERM)
        out, _ = ecu.communicate(timeout=10)
    own = json.loads(out.strip().splitlines()[-1])
    assert own["controller"] == name and own["fault"] == "none" and own["can_malformed"] == 0, own
    rows = list(csv.DictReader((tmp_path / "run.csv").open()))
    shown = {x["Status.Controller"] for x in rows if x["message"] == "Status" and x["Status.Mode"] == "Run"}
    assert shown == {NEW[name]}, shown
    rmse_log, n_log, _ = run_rmse_from_log(tmp_path / "run.csv", n_run=own["steps"])
    assert n_log == own["steps"], (n_log, own["steps"])
    assert abs(rmse_log / (own["rmse_m"] * 1e3) - 1.0) < SELF_TOL, (rmse_log, own)
    ref = offline(scn, name, own["steps"] / 1000.0)
    assert ref["steps"] == own["steps"] and ref["mode"] == "RUN", ref
    print(f"{name}: RMSE over CAN {own['rmse_m'] * 1e3:.5f} mm ({own['steps']} ticks), offline "
          f"{ref['rmse_m'] * 1e3:.5f} mm, ratio {own['rmse_m'] / ref['rmse_m']:.4f}; decoded log {rmse_log:.5f} mm")
    assert abs(own["rmse_m"] / ref["rmse_m"] - 1.0) < RMSE_TOL, (own, ref)
