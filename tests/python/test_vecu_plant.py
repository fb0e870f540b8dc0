"""The virtual ECU's hidden plant (issue 21): `assg_ecu --plant FILE` and a scenario's [plant],
[sensor] delay_s.  A plant file or overrides the plant refuses, a missing file and an actuator
delay the vECU does not model are refused with a message naming the cause (on the old code
--plant was an unknown option, the scenario's delays were dropped silently and a refused plant
said only "the plant or the sensor rejected the scenario")."""
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"

pytestmark = pytest.mark.needs_build(str(ECU), "fw-linux")

HEAD = """[scenario]
name = hidden
duration_s = 0.5
control_period_us = 1000
seed = 1
[trajectory]
shape = hold
offset_m = 0.25
[noise]
quantisation_m = 1e-6
"""


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(ECU), "--accel", "0", "--metrics", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def test_a_plant_file_and_overrides_run(tmp_path):
    scn = tmp_path / "hidden.ini"
    scn.write_text(HEAD + "[plant]\nmechanics.mass_kg = 25\nmechanics.coulomb_friction_n = 100\n"
                   "mechanics.stribeck_friction_n = 100\n[sensor]\ndelay_s = 0.003\n")
    r = _run("--plant", str(ROOT / "params" / "eha_default.ini"), "--scenario", str(scn))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.splitlines()[-1])["scenario"] == "hidden"


def test_a_missing_plant_file_is_refused():
    r = _run("--plant", "/nonexistent/plant.ini", "--duration", "0.1")
    assert r.returncode == 1
    assert "--plant /nonexistent/plant.ini" in r.stderr and "No such file" in r.stderr


def test_a_plant_the_model_refuses_is_named(tmp_path):
    scn = tmp_path / "bad.ini"
    scn.write_text(HEAD + "[plant]\nmechanics.coulomb_friction_n = 100\n")
    r = _run("--scenario", str(scn))
    assert r.returncode == 1
    assert "[mechanics] stribeck_friction_n: break-away force must be >= the Coulomb force" in r.stderr, r.stderr


def test_delays_the_vecu_cannot_give_are_refused(tmp_path):
    scn = tmp_path / "act.ini"
    scn.write_text(HEAD + "[actuator]\ndelay_s = 0.002\n")
    r = _run("--scenario", str(scn))
    assert r.returncode == 1 and "[actuator] delay_s is not modelled by the vECU" in r.stderr, r.stderr
    scn.write_text(HEAD + "[sensor]\ndelay_s = 0.1\n")
    r = _run("--scenario", str(scn))
    assert r.returncode == 1 and "the vECU delays at most 64" in r.stderr, r.stderr
