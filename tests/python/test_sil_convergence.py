"""Integration accuracy of the closed loop (the SIL issue's requirement): halving
the plant's integration sub-step (0.25 -> 0.125 ms) changes every controller's
RMSE on both evaluation scenarios by under 0.1 %, in the float and in the
fixed-point build.

History.  With the hand-set gains this held (0.03-0.04 %).  The first tuned gains
(J = RMSE only) sat close to the stability limit: the loops took part in the
relaxation oscillation of the pilot-operated checks while the load overruns a
retraction (docs/plant.md, "POCV limit cycle") and the RMSE moved by 0.3-1.0 %
per halving, not monotonically.  The tuning objective now also asks for
robustness (the slow corner of the sweep's plant box), penalises command chatter
above the motor's bandwidth, penalises a tuning run whose RMSE moves by more
than 0.1 % with half the sub-step and checks the fixed build (docs/sil.md, "Why
this objective").  With the committed files the largest of the 16 changes is
0.035 % and the next halving moves no run by more than 0.011 %.

The test checks the evaluation scenarios, which the tuner never ran, so it is
not guaranteed by the tuning: the POCV cycle is a threshold phenomenon (whether
one more switching cycle comes at its end depends on tiny differences of the
state), and a loop with switching elements can still be fragile there; with
tuning seed 2, ASSG's sinusoid changes by -0.34 %.  If a re-tuning makes this
test fail, look at the per-second error difference of the two runs before
loosening the bound."""
import configparser
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
pytestmark = pytest.mark.needs_build(SIL, "sil-bin")
MAX_CHANGE = 1e-3  # the 0.1 %


def default_substep() -> float:
    cp = configparser.ConfigParser(inline_comment_prefixes=("#", ";"))
    cp.read(ROOT / "params" / "eha_default.ini")
    return float(cp["solver"]["substep_max_s"])


def rmse(scenario: Path, controller: str, build: str) -> float:
    cmd = [str(SIL), "--scenario", str(scenario), "--controller", controller]
    if build == "fixed":
        cmd.append("--fixed")
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["rmse_m"]


@pytest.mark.parametrize("build", ["float", "fixed"])
@pytest.mark.parametrize("scenario", ["sine", "trapezoid"])
@pytest.mark.parametrize("controller", ["pid", "fpid", "smcpid", "assg"])
def test_halving_the_substep_changes_rmse_by_under_0_1_percent(tmp_path, scenario, controller, build):
    src = (ROOT / "scenarios" / f"{scenario}.ini").read_text()
    assert "[plant]" not in src
    half = tmp_path / f"{scenario}_half.ini"
    half.write_text(src + f"\n[plant]\nsolver.substep_max_s = {default_substep() / 2!r}\n")
    full = rmse(ROOT / "scenarios" / f"{scenario}.ini", controller, build)
    halved = rmse(half, controller, build)
    assert abs(halved - full) / full < MAX_CHANGE, (full, halved, f"{100 * (halved - full) / full:+.3f} %")
