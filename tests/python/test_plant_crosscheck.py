"""Cross-check of the C plant (host_sim/tools/eha_openloop) against the
independent stiff reference model tests/python/plant_ref.py (scipy BDF at
rtol 1e-9; test_reference_is_converged checks it against Radau).

Both run the same zero-order-held motor-speed/load profile from the same
initial state; the C plant with its default integrator settings (ROS2,
4 sub-steps per 1 ms control period).  Tolerances (see docs/plant.md,
"Integration"): over every 1 ms sample

    |y_C - y_ref|      <= 1e-4 m      (RMS <= 2e-5 m)
    |v_C - v_ref|      <= 0.02 m/s
    |pH_C - pH_ref|, |pR_C - pR_ref| <= 2 bar of a 150 bar range (RMS <= 0.1 bar)

The profiles exercise every valve of eq (3): POCV pilot opening, the rod-side
check valve in suction, the rod-side relief valve pumped up by the literal
valve set on retraction, and the head-side relief at the upper end stop.

The tool is taken from $EHA_OPENLOOP (set by `make test-python`) or
build/gcc-float/eha_openloop.
"""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plant_ref  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
INI = ROOT / "params" / "eha_default.ini"
DT = 1e-3

TOL_Y_MAX, TOL_Y_RMS = 1e-4, 2e-5
TOL_V_MAX = 0.02
TOL_P_MAX, TOL_P_RMS = 2.0e5, 0.1e5


def _tool() -> Path:
    path = Path(os.environ.get("EHA_OPENLOOP", ROOT / "build" / "gcc-float" / "eha_openloop"))
    if not path.exists():
        pytest.fail(f"{path} not found: run `make eha-tools` (or `make test-python`)")
    return path


def run_c(profile, t_end, x0, overrides, tmp_path: Path) -> dict[str, np.ndarray]:
    prof = tmp_path / "profile.txt"
    prof.write_text("".join(" ".join(repr(float(v)) for v in row) + "\n" for row in profile))
    args = [str(_tool()), "--params", str(INI), "--profile", str(prof), "--t-end", repr(t_end),
            "--dt", repr(DT), "--state", ",".join(repr(float(v)) for v in x0)]
    for ov in overrides:
        args += ["--set", ov]
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout
    data = np.genfromtxt(io.StringIO(out), delimiter=",", names=True)
    return {name: data[name] for name in data.dtype.names}


def compare(profile, t_end, y0, f0, overrides, tmp_path):
    p = plant_ref.load_params(INI, overrides)
    ph, pr = plant_ref.equilibrium(p, f0)
    x0 = [y0, 0.0, ph, pr, 0.0]
    ref = plant_ref.simulate(p, profile, DT, t_end, x0, method="BDF", rtol=1e-9)
    c = run_c(profile, t_end, x0, overrides, tmp_path)
    assert np.allclose(c["t_s"], ref["t_s"], atol=1e-9)
    err = {k: np.abs(c[k] - ref[k]) for k in ("y_m", "v_m_s", "p_head_pa", "p_rod_pa")}
    report = (f"max |dy| {err['y_m'].max():.2e} m, |dv| {err['v_m_s'].max():.2e} m/s, "
              f"|dpH| {err['p_head_pa'].max() / 1e5:.3f} bar, |dpR| {err['p_rod_pa'].max() / 1e5:.3f} bar")
    print(report)
    assert err["y_m"].max() <= TOL_Y_MAX, report
    assert math.sqrt(np.mean(err["y_m"] ** 2)) <= TOL_Y_RMS, report
    assert err["v_m_s"].max() <= TOL_V_MAX, report
    for k in ("p_head_pa", "p_rod_pa"):
        assert err[k].max() <= TOL_P_MAX, report
        assert math.sqrt(np.mean(err[k] ** 2)) <= TOL_P_RMS, report
    return c, ref


STEPS = [(0.0, 20.0, 200.0, 0.0), (0.2, -20.0, 200.0, 0.0), (0.4, 0.0, 200.0, 0.0)]


def test_benign_steps_pocv(tmp_path):
    """Extend, retract, stop with a 200 N load; the POCVs pilot open in turn."""
    c, ref = compare(STEPS, 0.6, 0.25, 200.0, [], tmp_path)
    assert ref["q_v2_m3_s"].max() > 1e-5  # rod-side POCV passing flow while extending
    assert ref["q_v1_m3_s"].min() < -1e-5  # head-side POCV returning oil while retracting
    assert c["q_v1_m3_s"].min() < -1e-5


def test_check_and_relief_literal(tmp_path):
    """Literal valve set: the rod check feeds suction while extending, and the
    retraction pumps the rod side up to its relief valve (tests/reference/README.md, Plant)."""
    c, ref = compare(STEPS, 0.6, 0.25, 200.0, ["valves.valve_set=literal"], tmp_path)
    p = plant_ref.load_params(INI, ["valves.valve_set=literal"])
    assert ref["q_v2_m3_s"].max() > 1e-5  # check valve opened
    assert ref["q_v4_m3_s"].max() > 1e-5  # relief valve opened
    assert ref["p_rod_pa"].max() > p.p_tank + p.dp_relief
    assert c["q_v4_m3_s"].max() > 1e-5


def test_relief_at_the_end_stop(tmp_path):
    """Drive into the upper end stop: head relief at 150 bar, end-stop contact,
    then retract and release the load."""
    prof = [(0.0, 20.0, 200.0, 0.0), (0.3, -20.0, 200.0, 0.0), (0.45, 0.0, 200.0, 0.0),
            (0.5, 0.0, 0.0, 0.0)]
    for vs in ("pocv", "literal"):
        c, ref = compare(prof, 0.6, 0.45, 200.0, [f"valves.valve_set={vs}"], tmp_path)
        assert ref["q_v3_m3_s"].max() > 1e-5
        assert ref["y_m"].max() > 0.5 + 0.02  # the penalty stop lets it pass by centimetres
        assert np.any(c["endstop"] == 1)


def test_sine_with_varying_load(tmp_path):
    """A 1 Hz speed sine (20 ms hold) with a 0.5 Hz load swing of +-200 N."""
    prof = [(k * 0.02, 8.0 * math.sin(2 * math.pi * k * 0.02),
             200.0 * math.cos(math.pi * k * 0.02), 0.0) for k in range(51)]
    compare(prof, 1.0, 0.25, 200.0, [], tmp_path)


def test_air_content_branch(tmp_path):
    """The optional pressure-dependent bulk modulus (0.1 % free air): the C plant
    inverts p(phi) in closed form, the reference integrates dp/dt with beta(p)."""
    compare(STEPS, 0.6, 0.25, 200.0, ["fluid.free_air_fraction_ratio=0.001"], tmp_path)


def test_reference_is_converged():
    """The reference's own error is far below the tolerances: Radau at rtol 1e-8
    and BDF at rtol 1e-9 agree to 1e-6 m and 1e-3 bar."""
    p = plant_ref.load_params(INI)
    ph, pr = plant_ref.equilibrium(p, 200.0)
    x0 = [0.25, 0.0, ph, pr, 0.0]
    a = plant_ref.simulate(p, STEPS, DT, 0.6, x0, method="Radau", rtol=1e-8)
    b = plant_ref.simulate(p, STEPS, DT, 0.6, x0, method="BDF", rtol=1e-9)
    assert np.max(np.abs(a["y_m"] - b["y_m"])) < 1e-6
    assert np.max(np.abs(a["p_head_pa"] - b["p_head_pa"])) < 100.0
    assert np.max(np.abs(a["p_rod_pa"] - b["p_rod_pa"])) < 100.0
