"""SIL change detector: every metric that ``assg_sil`` prints, for every
controller on both evaluation scenarios in both builds, equals the values
recorded in sil_change_detector.json, digit for digit.

This is a CHANGE DETECTOR, not a check of correctness: the recorded values were
produced by this code.  It fails on any change of the closed loop's numbers
(plant, sensor, controllers, runner, parameter files), so that a change is never
unnoticed; it says nothing about whether the old or the new numbers are right.
The runs are deterministic (seeded noise, fixed control period, deterministic
plant sub-steps), so on the same compiler and libm they repeat bit for bit and
the comparison is exact on the printed digits (the runner prints 9 significant
digits).  The file is compared against the same build in CI on the same gcc;
another compiler or libm may change the last digits (and, through the valve
limit cycles, more of them): regenerate it there rather than loosening it.

After a deliberate change, regenerate it and say in the commit message why the
numbers moved:

    make sil-bin
    PYTHONPATH=tools .venv/bin/python tests/python/test_sil_change_detector.py --regenerate

Beside the detector, two checks of behaviour: no run saturates or reports a
controller step error, and the fixed-point build's RMSE is within 2 % of the
float build's.  The ranking of the controllers is not pinned: it is a result of
the study (docs/results.md), not a property of the code.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
RECORD = Path(__file__).with_name("sil_change_detector.json")
SCENARIOS = {"sinusoid": "scenarios/sine.ini", "trapezoid": "scenarios/trapezoid.ini"}
CONTROLLERS = ("pid", "fpid", "smcpid", "assg")
BUILDS = ("float", "fixed")
CASES = [f"{t}/{b}/{c}" for t in SCENARIOS for b in BUILDS for c in CONTROLLERS]
pytestmark = pytest.mark.needs_build(str(SIL), "sil-bin")


def run(scenario: str, controller: str, build: str) -> dict:
    cmd = [str(SIL), "--scenario", scenario, "--controller", controller]
    if build == "fixed":
        cmd.append("--fixed")
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {r.stderr}")
    return json.loads(r.stdout)


def measure() -> dict:
    if not SIL.exists():
        raise FileNotFoundError(f"{SIL} is missing: make sil-bin")
    return {f"{t}/{b}/{c}": run(scen, c, b) for t, scen in SCENARIOS.items() for b in BUILDS for c in CONTROLLERS}


@pytest.fixture(scope="module")
def measured():
    return measure()


@pytest.mark.parametrize("case", CASES)
def test_every_printed_metric_is_unchanged(measured, case):
    want = json.loads(RECORD.read_text())[case]
    got = measured[case]
    assert set(got) == set(want), f"{case}: fields {sorted(set(got) ^ set(want))} differ"
    changed = {k: (want[k], got[k]) for k in want if got[k] != want[k]}
    assert not changed, (f"{case}: changed (recorded, now): {changed}; if the change is deliberate, regenerate "
                         f"{RECORD.name} (see this file's docstring)")


@pytest.mark.parametrize("case", CASES)
def test_no_saturation_and_no_step_error(measured, case):
    assert measured[case]["saturations"] == 0, measured[case]
    assert measured[case]["step_errors"] == 0, measured[case]


def test_fixed_build_rmse_is_within_2_percent_of_float(measured):
    for traj in SCENARIOS:
        for c in CONTROLLERS:
            f = measured[f"{traj}/float/{c}"]["rmse_m"]
            x = measured[f"{traj}/fixed/{c}"]["rmse_m"]
            assert abs(x - f) <= 0.02 * f, f"{traj} {c}: fixed {x}, float {f}"


if __name__ == "__main__":
    if "--regenerate" not in sys.argv[1:]:
        sys.exit(f"usage: {sys.argv[0]} --regenerate   (rewrites {RECORD.name} from build/host/assg_sil)")
    RECORD.write_text(json.dumps(measure(), indent=2, sort_keys=True) + "\n")
    print(f"wrote {RECORD}")
