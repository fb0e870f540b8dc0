"""The cost levers of a tuning run (docs/notes/tuning_cost.md): the runner's --abort-above
stops a run once its RMSE is sure to exceed a bound, and the tuner ranks an aborted
candidate behind every candidate that ran to the end; the checks (half sub-step, fixed
build) run on the finalists only."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import silrun, tune  # noqa: E402

SIL = ROOT / "build" / "host" / "assg_sil"
needs_sil = pytest.mark.needs_build(str(SIL), "sil-bin")
SCEN = "scenarios/tune_trapezoid.ini"


def sil(*args):
    return subprocess.run([str(SIL), "--scenario", str(ROOT / SCEN), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def rmse_from_csv(path: Path, n: int) -> float:
    """sqrt(sum of e^2 over the rows / n): the runner's RMSE, written from its CSV."""
    a = np.genfromtxt(path, delimiter=",", names=True)
    return math.sqrt(float(np.sum(a["err_m"] ** 2)) / n)


@needs_sil
@pytest.mark.parametrize("controller,fixed", [("pid", False), ("assg", False), ("assg", True)])
def test_abort_above_stops_at_the_first_step_the_bound_is_sure_and_reports_that_bound(tmp_path, controller, fixed):
    extra = ["--fixed"] if fixed else []
    full_csv = tmp_path / "full.csv"
    p = sil("--controller", controller, "--csv", str(full_csv), *extra)
    assert p.returncode == 0, p.stderr
    full = json.loads(p.stdout)
    assert full["aborted"] is False and full["steps_run"] == full["steps"] == 12000
    n = full["steps"]
    e2 = np.cumsum(np.genfromtxt(full_csv, delimiter=",", names=True)["err_m"] ** 2)
    bound = 0.5 * full["rmse_m"]
    # the first step k (1-based count) with sum_{i<k} e_i^2 > bound^2 n: computed from the full run's CSV
    k_ref = int(np.argmax(e2 > bound * bound * n)) + 1
    ab_csv = tmp_path / "abort.csv"
    p = sil("--controller", controller, "--csv", str(ab_csv), "--abort-above", f"{bound:.9g}", *extra)
    assert p.returncode == 0, p.stderr
    ab = json.loads(p.stdout)
    assert ab["aborted"] is True and ab["steps"] == n
    assert ab["steps_run"] == k_ref < n
    # rmse_m is the lower bound sqrt(sum e^2 / n) over the steps run: above the bound, below the full RMSE
    assert ab["rmse_m"] == pytest.approx(rmse_from_csv(ab_csv, n), rel=1e-6)
    assert bound < ab["rmse_m"] <= full["rmse_m"]
    # a bound the run never reaches changes nothing
    p = sil("--controller", controller, "--abort-above", f"{2 * full['rmse_m']:.9g}", *extra)
    never = json.loads(p.stdout)
    assert never["aborted"] is False and never["rmse_m"] == full["rmse_m"]


@needs_sil
@pytest.mark.parametrize("bad", ["0", "-1e-3", "nan", "inf", "1e-3x", ""])
def test_abort_above_refuses_what_is_not_a_positive_rmse(bad):
    p = sil("--controller", "pid", "--abort-above", bad)
    assert p.returncode == 2 and f"--abort-above '{bad}': expected a finite RMSE" in p.stderr and p.stdout == ""


def test_an_aborted_candidate_ranks_behind_every_finished_one_and_earlier_is_worse():
    info = [{"cost_m": 1e-3}, {"cost_m": 3e-3}]
    rule = tune.AbortRule.from_incumbent(info, 2.0)
    assert rule.thresholds == (2e-3, 6e-3)
    assert rule.j_floor == pytest.approx(2.0 * 2e-3)
    # a finished candidate below every threshold has J < j_floor; every aborted value is above it
    assert rule.value(1.0) == pytest.approx(rule.j_floor) and rule.value(0.1) > rule.value(0.9) > rule.j_floor
    assert tune.AbortRule.from_incumbent([{"cost_m": 1e-3}, {"failed": True, "cost_m": tune.FAIL_RMSE_M}], 2.0) is None
    assert tune.AbortRule.from_incumbent([{"cost_m": 1e-3}, {"rmse_m": 1e-3}], 2.0).thresholds == (2e-3,)


@needs_sil
def test_the_checks_run_on_the_finalists_only_and_the_file_gets_the_full_objective(tmp_path):
    """checks="final": the search's evaluations run the scenario x plant runs only (4 for the
    nominal plants), the candidates and the finalists also the 3 checks; J of the result is the
    full objective (its file gives it again)."""
    res = tune.tune_controller("pid", binary=SIL, root=ROOT, init_file=ROOT / "params" / "ctl_pid.ini",
                               plant_file=ROOT / "params" / "eha_default.ini", budget=16, seed=3, workers=2,
                               log=lambda m: None, checks="final", abort_factor=2.0, finalists=2,
                               derived_dir=tmp_path / "derived")
    obj = tune.Objective(SIL, "pid", ROOT / "params" / "ctl_pid.ini", ROOT, derived_dir=tmp_path / "derived")
    j_full, _ = obj.evaluate(res["written"], workers=2)
    assert res["J_tuned_m"] == pytest.approx(j_full, rel=1e-12)
    n_final = len(res["finalists_j_m"])
    assert n_final <= 2 + 2  # the 2 candidates and at most 2 search points
    searched = res["evaluations"] - 2
    # the search runs: 4 per finished evaluation, fewer for an aborted one; 7 per candidate (full J
    # after the 4-run search J), finalist and the written point
    assert res["sil_runs"] <= 4 * (searched + 2) + 7 * (n_final + 1)
    assert res["sil_steps_finalists"] == 12000 * 7 * (n_final + 1)
    assert res["J_tuned_m"] <= min(res["candidates_j_m"].values()) * (1 + 1e-12)


def test_silrun_passes_abort_above():
    cmd = silrun.build_command("/x/assg_sil", "s.ini", "pid", abort_above_m=1.5e-3, root="/")
    assert cmd[-2:] == ["--abort-above", "0.0015"]
    assert "--abort-above" not in silrun.build_command("/x/assg_sil", "s.ini", "pid", root="/")


def test_ipop_restarts_until_two_runs_agree_and_the_polish_finishes_the_job():
    """A two-basin function: the start lies in the worse basin (J = 0.5 at its floor), the global
    minimum J = 0 is at u = 0.8.  One CMA-ES run from the start converges to the local floor;
    the IPOP restarts (random starts, doubled population) find the global basin, stop when two
    runs agree (not on the budget), and the Nelder-Mead polish leaves J at its floor."""

    def two_basins(us):
        out = []
        for u in us:
            u = np.asarray(u)
            a = float(np.sum((u - 0.2) ** 2)) + 0.5
            b = 4.0 * float(np.sum((u - 0.8) ** 2)) + 0.1
            out.append(min(a, b))
        return out

    u0 = np.full(3, 0.2)
    one = tune.cma_search(two_basins, u0, two_basins([u0])[0], 20_000, seed=1, tol_rel=tune.TOL_FUN_REL)
    assert one["stop"] == "converged" and one["best_j"] == pytest.approx(0.5, abs=1e-4)
    r = tune.ipop_search(two_basins, u0, two_basins([u0])[0], 20_000, seed=1)
    assert r["stop"] == "converged" and r["evaluations"] < 20_000
    assert len(r["restarts"]) >= 2 and r["best_j"] == pytest.approx(0.1, rel=tune.AGREE_REL)
    pops = [x["population"] for x in r["restarts"]]
    assert all(b == 2 * a for a, b in zip(pops, pops[1:]))
    r2 = tune.ipop_search(two_basins, u0, two_basins([u0])[0], 20_000, seed=1)
    assert r2["best_j"] == r["best_j"] and r2["evaluations"] == r["evaluations"]  # a seed repeats exactly


def test_polish_is_bounded_and_keeps_its_budget():
    calls = []

    def slope(us):
        calls.extend(us)
        return [float(np.sum(u)) for u in us]  # minimum at the corner u = 0

    p = tune.polish(slope, np.full(4, 0.5), 2.0, 120)
    assert p["evaluations"] == len(calls) <= 120
    assert all(np.all((np.asarray(u) >= 0.0) & (np.asarray(u) <= 1.0)) for u in calls)
    assert p["best_j"] < 0.05
    q = tune.polish(slope, np.full(4, 0.5), 2.0, 120, method="Powell")
    assert q["evaluations"] <= 120 and q["best_j"] < 0.05
