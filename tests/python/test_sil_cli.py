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
    assert lines[0] == ("t_s,ref_m,pos_m,err_m,u_rpm,p_h_bar,p_r_bar,load_n,pred_m,pred_err_m,kp,ki,kd,delta,"
                        "y_ctl_m,u_applied_rpm,bulk_modulus_pa,mass_kg")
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


# ----------------------------------------------------------------- delays and drift
NOISELESS = """[scenario]
name = t
duration_s = 1.0
control_period_us = 1000
seed = 3
[trajectory]
shape = sine
offset_m = 0.25
amplitude_m = 0.05
frequency_hz = 2
[load]
points = 0:0 0.2:100
"""


def read_csv(path):
    import numpy as np

    return np.genfromtxt(path, delimiter=",", names=True)


def run_csv(tmp_path, text, controller="pid", name="s.ini"):
    p = write(tmp_path, text, name)
    csv = tmp_path / (name + ".csv")
    r = run(["--scenario", str(p), "--controller", controller, "--csv", str(csv)])
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip()), read_csv(csv)


@pytest.mark.parametrize("delay_s,ticks", [(0.0, 0), (0.005, 5), (0.0104, 10), (0.0226, 23)])
def test_sensor_delay_shifts_the_measurement_by_exactly_n_control_periods(tmp_path, delay_s, ticks):
    # no sensor noise: the measurement the controller gets equals the true position n steps earlier
    out, a = run_csv(tmp_path, NOISELESS + f"[sensor]\ndelay_s = {delay_s}\n")
    assert out["sensor_delay_steps"] == ticks and out["actuator_delay_steps"] == 0
    y_ctl, pos = a["y_ctl_m"], a["pos_m"]
    assert (y_ctl[ticks:] == pos[: len(pos) - ticks]).all()
    assert (y_ctl[:ticks + 1] == pos[0]).all()  # the first measurement until the delay has passed
    if ticks:
        assert not (y_ctl[ticks:] == pos[ticks:]).all()


@pytest.mark.parametrize("delay_s,ticks", [(0.003, 3), (0.01, 10)])
def test_actuator_delay_shifts_the_command_by_exactly_n_control_periods(tmp_path, delay_s, ticks):
    out, a = run_csv(tmp_path, NOISELESS + f"[actuator]\ndelay_s = {delay_s}\n")
    assert out["actuator_delay_steps"] == ticks
    u, ua = a["u_rpm"], a["u_applied_rpm"]
    assert (ua[:ticks] == 0.0).all()
    # the CSV prints u with 6 digits and the applied command with 9
    assert ua[ticks:] == pytest.approx(u[: len(u) - ticks], rel=1e-5, abs=1e-6)


def test_actuator_delay_reaches_the_plant(tmp_path):
    # the delayed command is what moves the piston: with 10 ms of actuator delay the plant follows the same path
    # as under a zero command for 10 steps (the piston settles a little from its initial state), then leaves it
    p0 = write(tmp_path, NOISELESS, "zero.ini")
    csv0 = tmp_path / "zero.csv"
    r = run(["--scenario", str(p0), "--controller", "pid", "--csv", str(csv0), "--set", "pid.kp=0",
             "--set", "pid.ki=0", "--set", "pid.kd=0"])
    assert r.returncode == 0, r.stderr
    a0 = read_csv(csv0)
    assert (a0["u_rpm"] == 0).all()
    _, a1 = run_csv(tmp_path, NOISELESS + "[actuator]\ndelay_s = 0.01\n", name="b.ini")
    assert (a1["pos_m"][:11] == a0["pos_m"][:11]).all()
    assert a1["pos_m"][12] != a0["pos_m"][12]


def test_drift_ramp_reaches_its_end_value_at_its_end_time(tmp_path):
    text = NOISELESS + "[drift]\nbulk_modulus_factor = 0.2:1 0.6:0.7\nmass_factor = 0.5:1 0.5:2\n"
    out, a = run_csv(tmp_path, text, controller="assg")
    assert out["drifting_params"] == 2
    beta, m = a["bulk_modulus_pa"], a["mass_kg"]
    b0, m0 = beta[0], m[0]
    i02, i04, i06 = (int(round(x / 1e-3)) for x in (0.2, 0.4, 0.6))
    assert (beta[: i02 + 1] == b0).all()
    assert beta[i04] == pytest.approx(0.85 * b0, rel=1e-9)  # half way
    assert beta[i06] == pytest.approx(0.7 * b0, rel=1e-12) and beta[i06 - 1] > 0.7 * b0
    assert (beta[i06:] == beta[i06]).all()
    assert np_monotone(beta[i02:i06 + 1])
    i05 = int(round(0.5 / 1e-3))
    assert (m[:i05] == m0).all() and (m[i05:] == 2 * m0).all()  # a step at 0.5 s


def np_monotone(x):
    import numpy as np

    return bool((np.diff(x) < 0).all())


# What the drift test checks is that the plant steps with the drifted parameters (the CSV test
# above shows only what is logged). Two runs whose plants follow the same parameter trajectory must
# be the same run: B drifts the default plant (beta0, m0) to (beta0/2, 2 m0), C starts from
# (beta0/2, 2 m0) and drifts by factors twice and half as large. Scaling by 2 is exact in binary
# floating point, so the runs agree to the CSV's printed digits; SAME_RUN_M is far below any
# physical effect and far above the print rounding (positions of ~0.25 m printed to >= 9 digits).
SAME_RUN_M = 1e-8
# Halving the bulk modulus and doubling the mass at 0.2-0.3 s, with 100 N of load and a 2 Hz,
# 50 mm sine, moves the piston by more than this after 0.3 s (measured: 0.80 mm at most); a drift
# that the plant ignored would leave it at 0 (the runs are noiseless).
DRIFT_EFFECT_M = 1e-5


def test_drift_changes_the_closed_loop(tmp_path):
    base, a = run_csv(tmp_path, NOISELESS, name="a.ini")
    drift, b = run_csv(tmp_path, NOISELESS + "[drift]\nbulk_modulus_factor = 0.2:1 0.3:0.5\n"
                       "mass_factor = 0.3:1 0.3:2\n", name="b.ini")
    beta0, m0 = a["bulk_modulus_pa"][0], a["mass_kg"][0]
    _, c = run_csv(tmp_path, NOISELESS + f"[plant]\nfluid.bulk_modulus_pa = {float(beta0) / 2!r}\n"
                   f"mechanics.mass_kg = {2 * float(m0)!r}\n[drift]\nbulk_modulus_factor = 0.2:2 0.3:1\n"
                   "mass_factor = 0.3:0.5 0.3:1\n", name="c.ini")
    t = a["t_s"]
    before, after = t < 0.2, t > 0.3
    # nothing changes before the drift starts; after it, the drifted plant moves differently ...
    assert (b["pos_m"][before] == a["pos_m"][before]).all()
    assert abs(b["pos_m"][after] - a["pos_m"][after]).max() > DRIFT_EFFECT_M
    assert drift["rmse_m"] != base["rmse_m"]
    # ... exactly as a plant that has those parameters: the plant steps with the drifted values
    assert abs(c["pos_m"] - b["pos_m"]).max() < SAME_RUN_M
    assert (c["bulk_modulus_pa"] == b["bulk_modulus_pa"]).all() and (c["mass_kg"] == b["mass_kg"]).all()


@pytest.mark.parametrize("section,text,line,field", [
    ("sensor", "delay_s = -0.001", 2, "delay_s"),
    ("sensor", "delay_s = nan", 2, "delay_s"),
    ("sensor", "delay_s = inf", 2, "delay_s"),
    ("sensor", "delay_s = 1.5", 2, "delay_s"),
    ("actuator", "delay_s = abc", 2, "delay_s"),
    ("sensor", "lag_s = 0.1", 2, "lag_s"),
    ("drift", "bulk_modulus_factor = 1:0.7 0.5:1", 2, "bulk_modulus_factor"),
    ("drift", "bulk_modulus_factor = 1:-0.7", 2, "bulk_modulus_factor"),
    ("drift", "mass_factor = 1:0", 2, "mass_factor"),
    ("drift", "mass_factor = 1:nan", 2, "mass_factor"),
    ("drift", "mass_factor = 1:1000", 2, "mass_factor"),
    ("drift", "mass_factor = 1", 2, "mass_factor"),
    ("drift", "mass_factor = 1:1 1:2 1:3", 2, "mass_factor"),
    ("drift", "stroke_factor = 1:2", 2, "stroke_factor"),
    ("drift", "mass_factor = 1:2\nmass_factor = 2:3", 3, "mass_factor"),
])
def test_bad_delay_or_drift_names_file_line_and_key(tmp_path, section, text, line, field):
    head = NOISELESS.count("\n")
    p = write(tmp_path, NOISELESS + f"[{section}]\n{text}\n")
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode == 1
    assert f"{p}:{head + line}:" in r.stderr and field in r.stderr, r.stderr


def test_delay_longer_than_the_ring_buffer_names_file_line(tmp_path):
    # 0.5 s at a 100 us control period is 5000 periods: more than the 1000 the runner holds
    text = NOISELESS.replace("control_period_us = 1000", "control_period_us = 100") + "[actuator]\ndelay_s = 0.5\n"
    p = write(tmp_path, text)
    r = run(["--scenario", str(p), "--controller", "pid"])
    assert r.returncode == 1
    assert f"{p}:{NOISELESS.count(chr(10)) + 2}: [actuator] delay_s" in r.stderr and "1000" in r.stderr, r.stderr


def test_adaptive_gain_bound_times_are_reported(tmp_path):
    p = write(tmp_path, NOISELESS)
    for ctl in ("assg", "pid"):
        r = run(["--scenario", str(p), "--controller", ctl])
        out = json.loads(r.stdout)
        keys = [f"{g}_at_{b}_s" for g in ("kp", "ki", "kd") for b in ("min", "max")]
        if ctl == "pid":
            assert all(out[k] is None for k in keys)
        else:
            assert all(0.0 <= out[k] <= out["duration_s"] + 1e-9 for k in keys)
            for g in ("kp", "ki", "kd"):
                assert out[f"{g}_at_min_s"] + out[f"{g}_at_max_s"] <= out["duration_s"] + 1e-9
    # gains frozen inside their bounds never touch them; gains with a zero-width interval always do
    r = run(["--scenario", str(p), "--controller", "assg", "--set", "adapt.eta_p=0", "--set", "adapt.eta_i=0",
             "--set", "adapt.eta_d=0", "--set", "adapt.kp_min=1", "--set", "adapt.kp_max=1000"])
    out = json.loads(r.stdout)
    assert out["kp_at_min_s"] == 0 and out["kp_at_max_s"] == 0, out


def test_the_ecu_limiter_key_runs_the_ecus_reference_and_checks_its_inputs(tmp_path):
    """[trajectory] limiter = ecu (issue 25): the reference goes through the ECU's generator and
    limiter from start_m (40 mm at 1 Hz: 1579 mm/s^2 of its own, below 90 % of the default 2000),
    inside the commanded range, joining the sine (checked here against the
    sine itself); start_m alone, a multisine and a sine the ECU would refuse are errors."""
    text = GOOD.replace("frequency_hz = 1\n", "frequency_hz = 1\nlimiter = ecu\nstart_m = 0.23\n")
    text = text.replace("duration_s = 0.5", "duration_s = 2").replace("amplitude_m = 0.05", "amplitude_m = 0.04")
    out = tmp_path / "lim.csv"
    r = run(["--scenario", str(write(tmp_path, text)), "--controller", "pid", "--csv", str(out)])
    assert r.returncode == 0, r.stderr
    rows = read_csv(out)
    ref = [float(x["ref_m"]) for x in rows]
    assert abs(ref[0] - 0.23) < 1e-4 and min(ref) >= 0.21 - 1e-6 and max(ref) <= 0.29 + 1e-6
    import math
    off = [k for k, x in enumerate(ref) if abs(x - (0.25 + 0.04 * math.sin(2 * math.pi * k * 1e-3))) > 1e-6]
    assert off and off[-1] < 1000  # joined within a second, exact from then on
    for bad, msg in ((GOOD.replace("frequency_hz = 1\n", "frequency_hz = 1\nstart_m = 0.2\n"), "start_m: needs limiter"),
                     (GOOD.replace("frequency_hz = 1\n", "frequency_hz = 3\nlimiter = ecu\n"), "refuses this sine"),
                     (GOOD.replace("shape = sine", "shape = multisine\nsines = 0.01:1\nlimiter = ecu")
                      .replace("amplitude_m = 0.05\nfrequency_hz = 1\n", ""), "no multisine")):
        r = run(["--scenario", str(write(tmp_path, bad, "bad.ini")), "--controller", "pid"])
        assert r.returncode != 0 and msg in r.stderr, r.stderr


def test_the_limiters_keys_without_limiter_ecu_are_refused_at_their_line(tmp_path):
    """[trajectory] v_max_mm_s, a_max_mm_s2 and start_m only act with limiter = ecu: without it they
    would be taken and ignored (issue 26: every input honoured or refused); a multisine with the
    limiter is refused at the limiter's line."""
    lines = GOOD.splitlines()
    at = lines.index("frequency_hz = 1") + 2  # 1-based line of a key added after it
    for key in ("v_max_mm_s = 500", "a_max_mm_s2 = 800", "start_m = 0.2"):
        text = GOOD.replace("frequency_hz = 1\n", f"frequency_hz = 1\n{key}\n")
        r = run(["--scenario", str(write(tmp_path, text, "k.ini")), "--controller", "pid"])
        name = key.split(" =")[0]
        assert r.returncode == 1 and f"k.ini:{at}: [trajectory] {name}: needs limiter = ecu" in r.stderr, r.stderr
    ms = (GOOD.replace("shape = sine", "shape = multisine\nsines = 0.01:1\nlimiter = ecu")
          .replace("amplitude_m = 0.05\nfrequency_hz = 1\n", ""))
    at = ms.splitlines().index("limiter = ecu") + 1
    r = run(["--scenario", str(write(tmp_path, ms, "m.ini")), "--controller", "pid"])
    assert r.returncode == 1 and f"m.ini:{at}: [trajectory] limiter: the ECU has no multisine" in r.stderr, r.stderr
