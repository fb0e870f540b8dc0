"""The SIL runner's command line and its input files: every malformed or
physically impossible input gets an error naming file:line and the field, and
a non-zero exit; a good run prints one JSON line with the documented fields."""
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"

pytestmark = pytest.mark.needs_build(SIL, "sil-bin")

GOOD = """[scenario]
name = t
duration_s = 0.5
control_period_us = 1000
seed = 3
[trajectory]
shape = sine
offset_m = 0.25
amplitude_m = 0.05
frequency_hz = 1
[load]
points = 0:0 0.2:100
[noise]
quantisation_m = 1e-6
white_std_m = 1e-6
[disturbance]
pulses = 0.1:0.05:50
"""


def run(args, cwd=ROOT):
    return subprocess.run([str(SIL), *args], cwd=cwd, capture_output=True, text=True, timeout=60)


def write(tmp_path, text, name="s.ini"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_scenario_prints_one_json_line_with_the_metrics(tmp_path):
    p = write(tmp_path, GOOD)
    for build in ([], ["--fixed"]):
        r = run(["--scenario", str(p), "--controller", "assg", *build])
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout.strip())
        for key in ("rmse_m", "are_pct", "max_abs_err_m", "energy_j", "saturations"):
            assert key in out
        assert out["build"] == ("fixed" if build else "float")
        assert out["steps"] == 500


def test_csv_has_one_row_per_step_and_the_documented_columns(tmp_path):
    p = write(tmp_path, GOOD)
    csv = tmp_path / "o.csv"
    r = run(["--scenario", str(p), "--controller", "pid", "--csv", str(csv)])
    assert r.returncode == 0, r.stderr
    lines = csv.read_text().splitlines()
    assert lines[0] == "t_s,ref_m,pos_m,err_m,u_rpm,p_h_bar,p_r_bar,load_n,pred_m,pred_err_m,kp,ki,kd,delta"
    assert len(lines) == 501


@pytest.mark.parametrize("old,new,line,field", [
    ("duration_s = 0.5", "duration_s = -1", 3, "duration_s"),
    ("duration_s = 0.5", "duration_s = abc", 3, "duration_s"),
    ("control_period_us = 1000", "control_period_us = 10.5", 4, "control_period_us"),
    ("shape = sine", "shape = square", 7, "shape"),
    ("amplitude_m = 0.05", "amplitude_m = -0.05", 9, "amplitude_m"),
    ("frequency_hz = 1", "frequency_hz = 0", 10, "frequency_hz"),
    ("points = 0:0 0.2:100", "points = 0:0 0.2:100000", 12, "points"),
    ("points = 0:0 0.2:100", "points = 0.3:0 0.2:100", 12, "points"),
    ("points = 0:0 0.2:100", "points = 0:0 0.2", 12, "points"),
    ("white_std_m = 1e-6", "white_std_m = -1e-6", 15, "white_std_m"),
    ("pulses = 0.1:0.05:50", "pulses = 0.1:-0.05:50", 17, "pulses"),
    ("seed = 3", "colour = red", 5, "colour"),
])
def test_malformed_scenario_names_file_line_and_field(tmp_path, old, new, line, field):
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new))
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode != 0
    assert f"{p}:{line}:" in r.stderr and field in r.stderr, r.stderr
    assert r.stdout == ""


def test_missing_required_field_and_unknown_section_are_errors(tmp_path):
    p = write(tmp_path, GOOD.replace("seed = 3\n", ""))
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode != 0 and "seed" in r.stderr
    p = write(tmp_path, GOOD + "[weather]\nrain = 1\n")
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode != 0 and "weather" in r.stderr


def test_trajectory_outside_the_stroke_is_rejected(tmp_path):
    p = write(tmp_path, GOOD.replace("offset_m = 0.25", "offset_m = 0.48"))
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode != 0 and "stroke" in r.stderr


def test_plant_override_is_checked_by_the_plant_loader(tmp_path):
    p = write(tmp_path, GOOD + "[plant]\nmechanics.mass_kg = -5\n")
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode != 0 and f"{p}:" in r.stderr


def test_controller_parameter_errors(tmp_path):
    p = write(tmp_path, GOOD)
    r = run(["--scenario", str(p), "--controller", "pid", "--set", "pid.kp=-3"])
    assert r.returncode != 0 and "kp" in r.stderr
    r = run(["--scenario", str(p), "--controller", "pid", "--set", "smc.c1=3"])
    assert r.returncode != 0 and "c1" in r.stderr
    bad = tmp_path / "ctl.ini"
    bad.write_text((ROOT / "params" / "ctl_smcpid.ini").read_text().replace("c0 = ", "c0 = 0*"))
    r = run(["--scenario", str(p), "--controller", "smcpid", "--params", str(bad)])
    assert r.returncode != 0 and f"{bad}:" in r.stderr and "c0" in r.stderr
    r = run(["--scenario", str(p), "--controller", "nope"])
    assert r.returncode == 2
