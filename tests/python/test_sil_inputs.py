"""Issue 26: the runner honours or refuses every input and every output line is true.

Every INI file (scenario, controller, plant) is read by one reader with one set of rules
(docs/sil_reference.md, "INI files"): no line limit a documented value can reach, no
continuation lines, repeated keys and sections refused with both lines, decimal numbers
only, errors as ``file:line: [section] key: what``.  Every JSON line parses (strictly: no
NaN) and an undefined metric is null."""
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"

pytestmark = pytest.mark.needs_build(SIL, "sil-bin")

HOLD = """[scenario]
name = t
duration_s = 0.2
control_period_us = 1000
seed = 3
[trajectory]
shape = hold
offset_m = 0.25
"""


def run(args):
    return subprocess.run([str(SIL), *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=120)


def write(tmp_path, text, name="s.ini"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def strict_json(line: str) -> dict:
    """json.loads that refuses NaN and Infinity (Python's default takes them; JSON has no such numbers)."""
    def no_constant(c):
        raise ValueError(f"{c} is not JSON")

    return json.loads(line, parse_constant=no_constant)


def ok(args) -> dict:
    r = run(args)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    return strict_json(lines[0])


def refused(args, *needles) -> str:
    r = run(args)
    assert r.returncode != 0 and r.stdout == "", (r.stdout, r.stderr)
    for n in needles:
        assert n in r.stderr, r.stderr
    return r.stderr


# ------------------------------------------------------------------------ JSON lines
@pytest.mark.parametrize("name", ['a"b\\c', "\\", '"', "semi;colon", "tab-free {}[],:", "x" * 63])
def test_every_json_line_parses_whatever_the_name(tmp_path, name):
    p = write(tmp_path, HOLD.replace("name = t", f"name = {name}"))
    for build in ([], ["--fixed"]):
        out = ok(["--scenario", p, "--controller", "assg", *build])
        assert out["scenario"] == name


def test_a_name_the_json_line_cannot_carry_as_given_is_refused(tmp_path):
    p = write(tmp_path, HOLD.replace("name = t", "name = caf\u00e9"))
    refused(["--scenario", p, "--controller", "pid"], f"{p}:2: [scenario] name:", "printable ASCII")


@pytest.mark.parametrize("duration,period,steps", [(0.15, 100000, 2), (0.06, 100000, 1), (0.2004, 1000, 200),
                                                   (0.01, 31, 323)])
def test_the_json_line_reports_the_duration_run(tmp_path, duration, period, steps):
    # the run is the nearest whole number of control periods, and the line says how long that is
    p = write(tmp_path, HOLD.replace("duration_s = 0.2", f"duration_s = {duration}")
              .replace("control_period_us = 1000", f"control_period_us = {period}"))
    out = ok(["--scenario", p, "--controller", "pid"])
    assert out["steps"] == steps
    assert out["duration_s"] == pytest.approx(steps * period * 1e-6, rel=1e-6)
    assert all(out[k] is not None for k in ("rmse_m", "max_abs_err_m", "u_hf_rms_rpm", "u_tv_rpm_per_s"))


def test_a_duration_shorter_than_half_a_period_is_refused(tmp_path):
    # 0.01 s at 100 ms: 0 steps, which printed "rmse_m": -nan with exit 0
    p = write(tmp_path, HOLD.replace("duration_s = 0.2", "duration_s = 0.01")
              .replace("control_period_us = 1000", "control_period_us = 100000"))
    refused(["--scenario", p, "--controller", "pid"], f"{p}:3: [scenario] duration_s:", "at least one")


def test_are_is_null_where_no_sample_defines_it(tmp_path):
    # ARE leaves out |r| < 1 mm: a reference at 0.5 mm leaves nothing, so the ARE is undefined (not 0)
    p = write(tmp_path, HOLD.replace("offset_m = 0.25", "offset_m = 0.0005"))
    out = ok(["--scenario", p, "--controller", "pid"])
    assert out["are_pct"] is None
    assert out["rmse_m"] is not None and out["rmse_m"] >= 0.0
    out = ok(["--scenario", write(tmp_path, HOLD, "h.ini"), "--controller", "pid"])
    assert isinstance(out["are_pct"], float)


# ------------------------------------------------------------------------ the reader's rules
def test_the_documented_64_load_points_and_32_pulses_fit_on_their_lines(tmp_path):
    # 64 groups like 0.030:101.0 and a long comment: Debian's libinih split the line at 200 characters
    t = np.round(np.arange(64) * 0.003, 6)
    f = np.round(100.0 + 3.0 * np.arange(64), 6)
    points = " ".join(f"{a:.6f}:{b:.6f}" for a, b in zip(t, f))
    pulses = " ".join(f"{0.1 + 0.002 * i:.6f}:0.001000:{1.0 + i:.6f}" for i in range(32))
    text = (HOLD + f"[load]\npoints = {points}   ; {'a comment that goes on ' * 12}\n"
            f"[disturbance]\npulses = {pulses}\n")
    assert max(len(line) for line in text.splitlines()) > 700
    p = write(tmp_path, text)
    csv = tmp_path / "o.csv"
    ok(["--scenario", p, "--controller", "pid", "--csv", csv])
    data = np.genfromtxt(csv, delimiter=",", names=True)
    # the load column is the piecewise-linear profile of all 64 points (held after the last)
    np.testing.assert_allclose(data["load_n"], np.interp(data["t_s"], t, f), rtol=0, atol=1e-5)
    p65 = write(tmp_path, HOLD + f"[load]\npoints = {points} 0.2:5\n", "p65.ini")
    refused(["--scenario", p65, "--controller", "pid"], f"{p65}:10: [load] points:", "1..64")


def test_a_line_longer_than_the_reader_takes_is_an_error_not_a_split(tmp_path):
    p = write(tmp_path, HOLD + "[load]\npoints = 0:0" + " " * 4100 + "\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:10:", "longer than 4095 characters")


def test_continuation_lines_are_refused_in_every_file(tmp_path):
    # libinih took an indented line as more of the value above it: 2000 N from t = 0, kp = 118.388
    p = write(tmp_path, HOLD + "[load]\npoints = 0:0 0.5:0 0.5:2000\n    1.0:2000 1.0:0\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:11:", "continuation lines are not read")
    ctl = (ROOT / "params" / "ctl_pid.ini").read_text()
    kp = re.search(r"^kp = .*$", ctl, re.M).group(0)
    c = write(tmp_path, ctl.replace(kp, kp + "\n    118.388"), "c.ini")
    line = ctl[: ctl.index(kp)].count("\n") + 2
    refused(["--scenario", write(tmp_path, HOLD, "h.ini"), "--controller", "pid", "--params", c],
            f"{c}:{line}:", "continuation lines are not read")


def test_repeated_keys_and_sections_are_refused_with_both_lines(tmp_path):
    h = write(tmp_path, HOLD, "h.ini")
    p = write(tmp_path, HOLD + "seed = 4\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:9: [trajectory] seed:", "unknown key")
    p = write(tmp_path, HOLD + "offset_m = 0.3\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:9: [trajectory] offset_m: repeated key (first at line 8)")
    p = write(tmp_path, HOLD + "[scenario]\nseed = 4\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:9: [scenario]: repeated section header (first at line 1)")
    ctl = (ROOT / "params" / "ctl_pid.ini").read_text()
    c = write(tmp_path, ctl + "[pid]\nkp = 1\n", "c.ini")
    n = ctl.count("\n")
    first = ctl[: ctl.index("[pid]")].count("\n") + 1
    refused(["--scenario", h, "--controller", "pid", "--params", c],
            f"{c}:{n + 1}: [pid]: repeated section header (first at line {first})")
    plant = (ROOT / "params" / "eha_default.ini").read_text()
    pl = write(tmp_path, plant + "[cylinder]\n", "p.ini")
    first = plant[: plant.index("[cylinder]")].count("\n") + 1
    refused(["--scenario", h, "--controller", "pid", "--plant", pl],
            f"{pl}:{plant.count(chr(10)) + 1}: [cylinder]: repeated section header (first at line {first})")


@pytest.mark.parametrize("file,old,new,needle", [
    ("scenario", "seed = 3", "seed = 0x10", "[scenario] seed: '0x10' is not a finite decimal number"),
    ("scenario", "seed = 3", "seed: 3", "'seed: 3': expected 'key = value'"),
    ("controller", "kp = ", "kp = 0x", "[pid] kp: '0x"),
    ("controller", "kp = ", "kp: ", "expected 'key = value'"),
    ("plant", "mass_kg = 10", "mass_kg = 0x14", "[mechanics] mass_kg: '0x14' is not a decimal number"),
    ("plant", "mass_kg = 10", "mass_kg: 20", "'mass_kg: 20': expected 'key = value'"),
])
def test_hex_numbers_and_colon_delimiters_are_refused(tmp_path, file, old, new, needle):
    src = {"scenario": HOLD, "controller": (ROOT / "params" / "ctl_pid.ini").read_text(),
           "plant": (ROOT / "params" / "eha_default.ini").read_text()}[file]
    assert old in src
    p = write(tmp_path, src.replace(old, new, 1), "x.ini")
    line = src[: src.index(old)].count("\n") + 1
    args = {"scenario": ["--scenario", p], "controller": ["--scenario", write(tmp_path, HOLD), "--params", p],
            "plant": ["--scenario", write(tmp_path, HOLD), "--plant", p]}[file]
    refused([*args, "--controller", "pid"], f"{p}:{line}:", needle)


# ------------------------------------------------------------------------ trajectories
def test_a_step_without_its_level_is_refused(tmp_path):
    # it stepped to 0 m, into the end stop; sine and trapezoid refuse their missing keys too
    p = write(tmp_path, HOLD.replace("shape = hold", "shape = step").replace("offset_m = 0.25", "offset_m = 0.2\n"
                                                                                 "start_s = 0.1"))
    refused(["--scenario", p, "--controller", "pid"], f"{p}:7: [trajectory] step_to_m: missing (shape = step")
    p = write(tmp_path, HOLD.replace("shape = hold", "shape = step").replace("offset_m = 0.25", "offset_m = 0.2\n"
                                                                                 "start_s = 0.1\nstep_to_m = 0.3"))
    ok(["--scenario", p, "--controller", "pid"])
    p = write(tmp_path, HOLD.replace("shape = hold", "shape = trapezoid").replace(
        "offset_m = 0.25", "low_m = 0.2\nhigh_m = 0.3\nrise_s = 0.1"))
    refused(["--scenario", p, "--controller", "pid"], "[trajectory] fall_s: missing (shape = trapezoid")


def test_a_key_the_shape_does_not_use_is_refused(tmp_path):
    p = write(tmp_path, HOLD + "amplitude_m = 0.1\n")
    refused(["--scenario", p, "--controller", "pid"], f"{p}:9: [trajectory] amplitude_m: not a key of shape = hold")


# ------------------------------------------------------------------------ error messages
def test_a_cross_field_error_of_a_set_option_blames_the_option(tmp_path):
    h = write(tmp_path, HOLD)
    err = refused(["--scenario", h, "--controller", "assg", "--set", "pid.kp=10000"],
                  "--set pid.kp=10000: [pid] kp: the [adapt] bounds kp_min..kp_max must contain it")
    assert "ctl_assg.ini" not in err
    # the same rule broken in the file names the file's line
    ctl = (ROOT / "params" / "ctl_assg.ini").read_text()
    kp = re.search(r"^kp = .*$", ctl, re.M).group(0)
    c = write(tmp_path, ctl.replace(kp, "kp = 10000"), "c.ini")
    line = ctl[: ctl.index(kp)].count("\n") + 1
    refused(["--scenario", h, "--controller", "assg", "--params", c], f"{c}:{line}: [pid] kp: the [adapt] bounds")


def test_errors_name_file_line_section_and_key(tmp_path):
    cases = [
        HOLD.replace("seed = 3\n", ""),
        HOLD + "[weather]\nrain = 1\n",
        HOLD.replace("shape = hold", "shape = sine"),
        HOLD + "[noise]\nsine_amp_m = 1e-3\n",
        HOLD + "[plant]\nvalves.relief_crack_bar = 1\n",
        HOLD.replace("offset_m = 0.25", "offset_m = 0.9"),
    ]
    for i, text in enumerate(cases):
        p = write(tmp_path, text, f"e{i}.ini")
        err = refused(["--scenario", p, "--controller", "pid"])
        assert re.match(rf"^assg_sil: {re.escape(str(p))}:\d+: \[\w+\] [\w.]+: \S", err), err


def test_the_firmware_parameter_generator_refuses_repeats_like_the_reader(tmp_path):
    # firmware/tools/gen_params.py reads the same files for the images' compiled-in defaults
    import sys

    gen = ROOT / "firmware" / "tools" / "gen_params.py"
    for text, needle in (("[a]\nk = 1\nk = 2\n", ":3: [a] k: repeated key (first at line 2)"),
                         ("[a]\nk = 1\n[a]\nm = 2\n", ":3: [a]: repeated section header (first at line 1)")):
        p = write(tmp_path, text, "d.ini")
        r = subprocess.run([sys.executable, str(gen), str(tmp_path / "o.h"), str(p)], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode != 0 and f"{p}{needle}" in r.stderr, r.stderr

