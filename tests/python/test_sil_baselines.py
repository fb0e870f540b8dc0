"""Issue 20's baselines in the SIL runner (assg_sil --controller pid_ff|assg_ff|adrc|smithpid):

- each runs with its committed params/ctl_<name>.ini in both builds;
- a bad file or --set is refused naming file:line (or the option) and the key, also for the
  cross-field rules (feedforward bound, omega T, Kv T, a whole delay);
- the nested points are exact in the closed loop: pid_ff with k_v = k_a = 0 gives the PID's
  trace, assg_ff with 0, 0 ASSG's, smithpid with delay 0 the PID's (both builds);
- the feedforward gets the reference's analytic derivatives: with the plant held still by a
  long actuator delay the two loops see the same measurement, and u(pid_ff) - u(pid) equals
  k_v r' + k_a r'' written from the trajectory's formula here (sine and trapezoid);
- ADRC against a double-precision model of Gao's bandwidth-parameterised law with Herbst's
  current discrete observer (ZOH), fed the saturated command, over the same held-still window.
"""
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
NEW = ("pid_ff", "assg_ff", "adrc", "smithpid")
BUILDS = ([], ["--fixed"])

pytestmark = pytest.mark.needs_build(SIL, "sil-bin")

SINE = """[scenario]
name = t
duration_s = 1.0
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
white_std_m = 2e-6
[disturbance]
pulses = 0.5:0.05:50
"""

TRAP = """[scenario]
name = t
duration_s = 1.2
control_period_us = 1000
seed = 5
[trajectory]
shape = trapezoid
low_m = 0.15
high_m = 0.2
start_s = 0.1
rise_s = 0.4
hold_high_s = 0.2
fall_s = 0.3
hold_low_s = 0.2
[load]
points = 0:0 0.2:100
[noise]
quantisation_m = 1e-6
white_std_m = 2e-6
"""


def run(args):
    return subprocess.run([str(SIL), *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def run_ok(tmp_path, text, controller, *extra, name="s.ini"):
    p = tmp_path / name
    p.write_text(text)
    csv = tmp_path / f"{name}.{controller}.{len(list(tmp_path.iterdir()))}.csv"
    r = run(["--scenario", str(p), "--controller", controller, "--csv", str(csv), *extra])
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip()), np.genfromtxt(csv, delimiter=",", names=True)


def sections(path):
    """An INI file as {section: [lines]} (comments dropped)."""
    out, cur = {}, None
    for line in Path(path).read_text().splitlines():
        s = line.strip()
        if s.startswith("[") and s.endswith("]"):
            cur = s[1:-1]
            out[cur] = []
        elif cur is not None and s and not s.startswith(";"):
            out[cur].append(s)
    return out


def write_without(tmp_path, src, drop, name):
    """src without its sections ``drop``: the smaller controller's file with the same values."""
    text = "".join(f"[{sec}]\n" + "".join(x + "\n" for x in lines)
                   for sec, lines in sections(src).items() if sec not in drop)
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("controller", NEW)
@pytest.mark.parametrize("build", BUILDS, ids=["float", "fixed"])
def test_each_new_controller_runs_with_its_committed_file(tmp_path, controller, build):
    for text in (SINE, TRAP):
        out, a = run_ok(tmp_path, text, controller, *build)
        assert out["controller"] == controller and out["build"] == ("fixed" if build else "float")
        assert out["step_errors"] == 0 and out["saturations"] == 0
        # it tracks: the error stays below a tenth of the motion (an open loop would not)
        assert out["rmse_m"] < 5e-3, out
        assert len(a) == out["steps"]


@pytest.mark.parametrize("controller,sets,line_key,word", [
    # the feedforward's bound: 2 rpm/(mm/s) x 10000 mm/s > 16384 rpm
    ("pid_ff", ["ff.k_v_rpm_per_mm_s=2", "ff.rd_max_mm_s=10000"], "ff.k_v_rpm_per_mm_s=2", "16384"),
    ("assg_ff", ["ff.k_a_rpm_per_mm_s2=0.9", "ff.rdd_max_mm_s2=30000"], "ff.k_a_rpm_per_mm_s2=0.9", "16384"),
    ("adrc", ["adrc.omega_o_rad_s=1001"], None, "outside"),  # the range first
    ("adrc", ["adrc.omega_o_rad_s=900", "adrc.omega_c_rad_s=10"], None, None),  # inside: runs
    ("smithpid", ["smith.delay_periods=2.5"], "smith.delay_periods=2.5", "whole number"),
    ("smithpid", ["smith.delay_periods=33"], "smith.delay_periods=33", "outside"),
])
def test_bad_sets_are_refused_naming_the_option_and_key(tmp_path, controller, sets, line_key, word):
    p = tmp_path / "s.ini"
    p.write_text(SINE)
    args = ["--scenario", str(p), "--controller", controller]
    for s in sets:
        args += ["--set", s]
    r = run(args)
    if word is None:
        assert r.returncode == 0, r.stderr
        return
    assert r.returncode == 1 and word in r.stderr, r.stderr
    if line_key is not None:
        assert f"--set {line_key}:" in r.stderr, r.stderr


def test_adrc_omega_t_above_one_is_refused_at_its_line(tmp_path):
    # 2 ms period: omega_o = 600 rad/s gives omega_o T = 1.2 > 1 (adrc.h ASSG_ADRC_WT_MAX)
    p = tmp_path / "s.ini"
    p.write_text(SINE.replace("control_period_us = 1000", "control_period_us = 2000"))
    bad = tmp_path / "ctl_adrc.ini"
    text = (ROOT / "params" / "ctl_adrc.ini").read_text()
    lines = text.splitlines()
    i = next(n for n, x in enumerate(lines) if x.startswith("omega_o_rad_s"))
    lines[i] = "omega_o_rad_s = 600"
    bad.write_text("\n".join(lines) + "\n")
    r = run(["--scenario", str(p), "--controller", "adrc", "--params", str(bad)])
    assert r.returncode == 1 and f"{bad}:{i + 1}: [adrc] omega_o_rad_s: omega_o T = 1.2" in r.stderr, r.stderr


def test_smith_kv_t_of_16_is_refused_at_its_line(tmp_path):
    # 20 ms period: Kv = 800 mm/s per rpm gives Kv T = 16, the edge of the Q4.27 coefficient
    p = tmp_path / "s.ini"
    p.write_text(SINE.replace("control_period_us = 1000", "control_period_us = 20000"))
    bad = tmp_path / "ctl_smithpid.ini"
    lines = (ROOT / "params" / "ctl_smithpid.ini").read_text().splitlines()
    i = next(n for n, x in enumerate(lines) if x.startswith("kv_mm_s_per_rpm"))
    lines[i] = "kv_mm_s_per_rpm = 800"
    bad.write_text("\n".join(lines) + "\n")
    r = run(["--scenario", str(p), "--controller", "smithpid", "--params", str(bad)])
    assert r.returncode == 1 and f"{bad}:{i + 1}: [smith] kv_mm_s_per_rpm: Kv T = 16" in r.stderr, r.stderr


def test_ff_bound_in_a_file_names_its_line_and_missing_keys_are_errors(tmp_path):
    p = tmp_path / "s.ini"
    p.write_text(SINE)
    lines = (ROOT / "params" / "ctl_pid_ff.ini").read_text().splitlines()
    i = next(n for n, x in enumerate(lines) if x.startswith("k_v_rpm_per_mm_s"))
    lines[i] = "k_v_rpm_per_mm_s = 9"  # 9 x 2000 mm/s = 18000 rpm > 16384
    bad = tmp_path / "ctl_pid_ff.ini"
    bad.write_text("\n".join(lines) + "\n")
    r = run(["--scenario", str(p), "--controller", "pid_ff", "--params", str(bad)])
    assert r.returncode == 1 and f"{bad}:{i + 1}: [ff] k_v_rpm_per_mm_s: k_v rd_max + k_a rdd_max" in r.stderr
    del lines[i]
    bad.write_text("\n".join(lines) + "\n")
    r = run(["--scenario", str(p), "--controller", "pid_ff", "--params", str(bad)])
    assert r.returncode == 1 and "k_v_rpm_per_mm_s: missing" in r.stderr, r.stderr
    # a key of another controller
    r = run(["--scenario", str(p), "--controller", "adrc", "--set", "pid.kp=3"])
    assert r.returncode == 1 and "not a parameter of controller adrc" in r.stderr, r.stderr


@pytest.mark.parametrize("big,small,drop,zero", [
    ("pid_ff", "pid", ("ff",), ["ff.k_v_rpm_per_mm_s=0", "ff.k_a_rpm_per_mm_s2=0"]),
    ("assg_ff", "assg", ("ff",), ["ff.k_v_rpm_per_mm_s=0", "ff.k_a_rpm_per_mm_s2=0"]),
    ("smithpid", "pid", ("smith",), ["smith.delay_periods=0"]),
])
@pytest.mark.parametrize("build", BUILDS, ids=["float", "fixed"])
def test_nested_point_gives_exactly_the_smaller_controllers_trace(tmp_path, big, small, drop, zero, build):
    small_file = write_without(tmp_path, ROOT / "params" / f"ctl_{big}.ini", drop, f"ctl_{small}.ini")
    for text in (SINE, TRAP + "[sensor]\ndelay_s = 0.004\n"):
        _, a = run_ok(tmp_path, text, small, "--params", str(small_file), *build)
        _, b = run_ok(tmp_path, text, big, *build, *[x for s in zero for x in ("--set", s)])
        for col in ("pos_m", "u_rpm", "err_m"):
            assert (a[col] == b[col]).all(), col
        # the comparison can fail: the controller's own mechanism on changes the trace
        on = ["--set", "ff.k_v_rpm_per_mm_s=0.2"] if big != "smithpid" else ["--set", "smith.delay_periods=4"]
        _, c = run_ok(tmp_path, text, big, *build, *on)
        assert not (a["u_rpm"] == c["u_rpm"]).all()


def ref_derivatives(shape, t):
    """r' [m/s] and r'' [m/s^2] of SINE's and TRAP's trajectories, from their formulas."""
    if shape == "sine":
        w = 2 * math.pi * 1.0
        return 0.05 * w * np.cos(w * t), -0.05 * w * w * np.sin(w * t)
    rd = np.zeros_like(t)
    rise = (t >= 0.1) & (t < 0.5)
    fall = (t >= 0.7) & (t < 1.0)
    rd[rise] = 0.05 / 0.4
    rd[fall] = -0.05 / 0.3
    return rd, np.zeros_like(t)


HOLD = "[actuator]\ndelay_s = 0.9\n"  # the plant gets 0 rpm for 900 steps: both loops measure alike


@pytest.mark.parametrize("shape,text", [("sine", SINE.replace("duration_s = 1.0", "duration_s = 0.9")),
                                        ("trapezoid", TRAP.replace("duration_s = 1.2", "duration_s = 0.9"))])
@pytest.mark.parametrize("build", BUILDS, ids=["float", "fixed"])
def test_the_feedforward_is_kv_rd_plus_ka_rdd_of_the_analytic_derivatives(tmp_path, shape, text, build):
    kv, ka = 0.3, 0.004
    pid_file = write_without(tmp_path, ROOT / "params" / "ctl_pid_ff.ini", ("ff",), "ctl_pid.ini")
    _, a = run_ok(tmp_path, text + HOLD, "pid", "--params", str(pid_file), *build)
    _, b = run_ok(tmp_path, text + HOLD, "pid_ff", *build, "--set", f"ff.k_v_rpm_per_mm_s={kv}",
                  "--set", f"ff.k_a_rpm_per_mm_s2={ka}")
    assert (a["y_ctl_m"] == b["y_ctl_m"]).all()
    rd, rdd = ref_derivatives(shape, a["t_s"])
    want = kv * rd * 1e3 + ka * rdd * 1e3  # rpm per mm/s and per mm/s^2
    # up to the first step where either command reaches its limit (the integrators then differ)
    lim = (np.abs(b["u_rpm"]) >= 599.0) | (np.abs(a["u_rpm"]) >= 599.0)
    n = int(np.argmax(lim)) if lim.any() else len(lim)
    unsat = np.arange(len(lim)) < n
    assert n > 100
    got = (b["u_rpm"] - a["u_rpm"])[unsat]
    # the CSV prints u with 6 digits; the fixed build rounds r', r'' and the products to Q16.16
    assert got == pytest.approx(want[unsat], abs=1e-3 * 600 + (0.02 if build else 0.0))
    assert np.abs(want).max() > 10.0  # the feedforward is not negligible here


def adrc_model(r, rd, rdd, y, T, wc, wo, b0, umax):
    """Linear ADRC in double precision, written from the papers: Gao 2003 (bandwidth
    parameterisation, u = (wc^2 (r - z1) + 2 wc (r' - z2) + r'' - z3) / b0), Herbst 2013 (the
    current discrete ESO of the ZOH model, beta = exp(-wo T): l1 = 1 - beta^3,
    l2 = 3/(2T) (1 - beta)^2 (1 + beta), l3 = (1 - beta)^3 / T^2), the saturated command fed back."""
    beta = math.exp(-wo * T)
    L = np.array([1 - beta**3, 1.5 / T * (1 - beta) ** 2 * (1 + beta), (1 - beta) ** 3 / T**2])
    A = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    B = np.array([b0 * T * T / 2, b0 * T, 0])
    x = None
    u_prev = 0.0
    out = []
    for k in range(len(y)):
        if x is None:
            x = np.array([y[k], 0.0, 0.0])  # the first sample initialises the position estimate
        else:
            x = A @ x + B * u_prev  # prediction with the command applied
            x = x + L * (y[k] - x[0])  # current correction
        u = (wc * wc * (r[k] - x[0]) + 2 * wc * (rd[k] - x[1]) + rdd[k] - x[2]) / b0
        u = min(max(u, -umax), umax)
        out.append(u)
        u_prev = u
    return np.array(out)


@pytest.mark.parametrize("build", BUILDS, ids=["float", "fixed"])
def test_adrc_matches_a_double_precision_model_of_its_equations(tmp_path, build):
    text = SINE.replace("duration_s = 1.0", "duration_s = 0.9") + HOLD
    _, a = run_ok(tmp_path, text, "adrc", *build)
    ini = {k.strip(): float(v) for sec in sections(ROOT / "params" / "ctl_adrc.ini").values()
           for k, v in (x.split("=", 1) for x in sec)}
    t = a["t_s"]
    r = a["ref_m"] * 1e3
    rd, rdd = (d * 1e3 for d in ref_derivatives("sine", t))
    want = adrc_model(r, rd, rdd, a["y_ctl_m"] * 1e3, 1e-3, ini["omega_c_rad_s"], ini["omega_o_rad_s"],
                      ini["b0_mm_s2_per_rpm"], ini["u_max_rpm"])
    assert np.abs(want).max() > 50.0  # the command moves well inside and against its limits
    assert a["u_rpm"] == pytest.approx(want, rel=1e-4, abs=0.05 if build else 2e-3)
