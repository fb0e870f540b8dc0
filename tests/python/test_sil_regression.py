"""SIL regression: every controller's RMSE on both evaluation scenarios, in
both builds, stays within a tolerance of the pinned values in
sil_regression.json, and the RMSE ordering of the four controllers is the
pinned one.  Runs are deterministic (seeded noise, fixed-step plant), so the
tolerance only absorbs compiler and libm differences between machines.

After a deliberate change (re-tuning, a plant change), re-pin with
    PYTHONPATH=tools .venv/bin/python tests/python/test_sil_regression.py --pin
and say why in the commit message.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
PINS = Path(__file__).with_name("sil_regression.json")
SCENARIOS = {"sinusoid": "scenarios/sine.ini", "trapezoid": "scenarios/trapezoid.ini"}
CONTROLLERS = ("pid", "fpid", "smcpid", "assg")
BUILDS = ("float", "fixed")
REL_TOL = 0.01  # 1 % of the pinned RMSE


def run(scenario: str, controller: str, build: str) -> dict:
    cmd = [str(SIL), "--scenario", scenario, "--controller", controller]
    if build == "fixed":
        cmd.append("--fixed")
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {r.stderr}")
    return json.loads(r.stdout)


def measure() -> dict:
    out = {}
    for traj, scen in SCENARIOS.items():
        for build in BUILDS:
            runs = {c: run(scen, c, build) for c in CONTROLLERS}
            rm = {c: r["rmse_m"] for c, r in runs.items()}
            out[f"{traj}/{build}"] = {"rmse_m": rm, "order_worst_to_best": sorted(rm, key=rm.get, reverse=True),
                                      "saturations": {c: r["saturations"] for c, r in runs.items()},
                                      "step_errors": {c: r["step_errors"] for c, r in runs.items()}}
    return out


@pytest.fixture(scope="module")
def measured():
    if not SIL.exists():
        pytest.fail(f"{SIL} is missing: run `make sil-bin` (`make test-python` builds it first)", pytrace=False)
    return measure()


@pytest.mark.parametrize("case", [f"{t}/{b}" for t in SCENARIOS for b in BUILDS])
def test_rmse_stays_at_the_pinned_values(measured, case):
    pins = json.loads(PINS.read_text())[case]
    for c in CONTROLLERS:
        want, got = pins["rmse_m"][c], measured[case]["rmse_m"][c]
        assert abs(got - want) <= REL_TOL * want, f"{case} {c}: RMSE {got * 1e3:.4f} mm, pinned {want * 1e3:.4f} mm"


@pytest.mark.parametrize("case", [f"{t}/{b}" for t in SCENARIOS for b in BUILDS])
def test_controller_ordering_stays_the_pinned_one(measured, case):
    pins = json.loads(PINS.read_text())[case]
    assert measured[case]["order_worst_to_best"] == pins["order_worst_to_best"]


@pytest.mark.parametrize("case", [f"{t}/{b}" for t in SCENARIOS for b in BUILDS])
def test_no_saturation_and_no_step_error(measured, case):
    assert all(v == 0 for v in measured[case]["saturations"].values()), measured[case]["saturations"]
    assert all(v == 0 for v in measured[case]["step_errors"].values()), measured[case]["step_errors"]


def test_fixed_build_rmse_is_within_2_percent_of_float(measured):
    for traj in SCENARIOS:
        for c in CONTROLLERS:
            f, x = measured[f"{traj}/float"]["rmse_m"][c], measured[f"{traj}/fixed"]["rmse_m"][c]
            assert abs(x - f) <= 0.02 * f, f"{traj} {c}: fixed {x}, float {f}"


if __name__ == "__main__" and "--pin" in sys.argv:
    PINS.write_text(json.dumps(measure(), indent=2) + "\n")
    print(f"pinned {PINS}")
