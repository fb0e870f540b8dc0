"""The plant integrates whatever the controller commands (issue 11, item 4).

A physical limit cycle is a result; a numerical failure of the plant
(``assg_sil`` exits with "plant step ... failed", EHA_ERR_NUMERIC) is a defect.

- The high-gain PID of issue 11 (kp 87 rpm/mm, ki 7318, kd 0.289) runs the whole
  sinusoid on both valve sets.  On the pilot-operated checks it drives the valve
  circuit into a limit cycle (RMSE about 6 mm); the test also checks that this
  is the plant's behaviour and not the integrator's: halving the sub-step moves
  its RMSE by under 2 % (measured 0.1 %).
- 30 random PID gain sets drawn log-uniformly from the tuner's search space
  (``tune.SPACES["pid"]``, fixed seed), 2 s of the sinusoid each, on both valve
  sets: none may end in a plant failure.  Most of these loops are unstable and
  drive the piston into the end stops and the relief valves at full speed.

Needs build/host/assg_sil (``make sil-bin``); a missing binary is a failure.
"""
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from assg_tools import tune

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
HIGH_GAIN = ("pid.kp=87", "pid.ki=7318", "pid.kd=0.289")
VALVE_SETS = ("pocv", "literal")
N_RANDOM = 30
SEED = 20261219


def scenario(tmp_path: Path, valve_set: str, duration_s: float | None = None, substep_s: float | None = None) -> Path:
    src = (ROOT / "scenarios" / "sine.ini").read_text()
    assert "[plant]" not in src
    if duration_s is not None:
        lines = [f"duration_s = {duration_s}" if ln.strip().startswith("duration_s") else ln for ln in src.splitlines()]
        src = "\n".join(lines) + "\n"
    extra = f"\n[plant]\nvalves.valve_set = {valve_set}\n"
    if substep_s is not None:
        extra += f"solver.substep_max_s = {substep_s!r}\n"
    name = f"sine_{valve_set}_{duration_s}_{substep_s}.ini"
    path = tmp_path / name
    path.write_text(src + extra)
    return path


def run(scen: Path, sets: tuple[str, ...]) -> subprocess.CompletedProcess:
    assert SIL.exists(), f"{SIL} is missing: make sil-bin"
    cmd = [str(SIL), "--scenario", str(scen), "--controller", "pid"]
    for s in sets:
        cmd += ["--set", s]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


def rmse(proc: subprocess.CompletedProcess) -> float:
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)["rmse_m"]


@pytest.mark.parametrize("valve_set", VALVE_SETS)
def test_high_gain_pid_runs_the_whole_sinusoid(tmp_path, valve_set):
    proc = run(scenario(tmp_path, valve_set), HIGH_GAIN)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["steps"] == 20000 and math.isfinite(out["rmse_m"]), out


def test_high_gain_pid_limit_cycle_is_resolved_by_the_integrator(tmp_path):
    full = rmse(run(scenario(tmp_path, "pocv"), HIGH_GAIN))
    half = rmse(run(scenario(tmp_path, "pocv", substep_s=1.25e-4), HIGH_GAIN))
    assert full > 1e-3, f"expected the POCV limit cycle (RMSE of mm), got {full * 1e3:.3f} mm"
    assert abs(half - full) / full < 0.02, (full, half)


def random_gains(n: int, seed: int) -> list[tuple[str, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        sets = []
        for d in tune.SPACES["pid"]:
            u = rng.uniform()
            if d.log:
                x = 10.0 ** (math.log10(d.lo) + u * (math.log10(d.hi) - math.log10(d.lo)))
            else:
                x = d.lo + u * (d.hi - d.lo)
            sets.append(f"{d.key}={x:.6g}")
        out.append(tuple(sets))
    return out


@pytest.mark.parametrize("valve_set", VALVE_SETS)
def test_random_gains_from_the_tuners_space_never_fail_the_plant(tmp_path, valve_set):
    scen = scenario(tmp_path, valve_set, duration_s=2)
    failed = []
    for sets in random_gains(N_RANDOM, SEED):
        proc = run(scen, sets)
        if proc.returncode != 0:
            failed.append((sets, proc.stderr.strip()))
    assert not failed, f"{len(failed)} of {N_RANDOM} runs failed on {valve_set}:\n" + "\n".join(map(str, failed))
