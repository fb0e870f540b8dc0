"""The committed study (results/, written by `make study`) keeps the promises of the
procedure: every condition and controller tuned with at least 3 seeds, and a controller's
J never above that of a simpler controller it contains on the same condition and seed
(within the nesting tolerance study.NEST_TOL).  It reads the files; it runs nothing."""
import csv
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import study  # noqa: E402

RESULTS = ROOT / "results"


def rows(name):
    with open(RESULTS / name, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_every_condition_and_controller_has_three_seeds():
    seeds = defaultdict(set)
    for r in rows("study_tuning.csv"):
        seeds[(r["condition"], r["controller"])].add(r["seed"])
    conds = {c for c, _ in seeds}
    assert conds >= {"nominal", "delay_5ms", "delay_10ms", "mismatch", "drift", "paper_like"}
    for c in conds:
        for ctl in ("pid", "fpid", "smcpid", "assg"):
            assert len(seeds[(c, ctl)]) >= 3, (c, ctl)


def test_nesting_order_holds_on_the_committed_study():
    j = {(r["condition"], r["controller"], r["seed"]): float(r["J"]) for r in rows("study_tuning.csv")}
    checked = 0
    for (cond, big, seed), jb in j.items():
        for small in study.tune.NESTS.get(big, ()):
            js = j[(cond, small, seed)]
            assert jb <= js * (1 + study.nest_tol(big, small)), (cond, big, small, seed, jb, js)
            checked += 1
    assert checked == 4 * 6 * 3  # FPID>PID, SMCPID>PID, ASSG>SMCPID, ASSG>PID per condition and seed


def test_every_tuned_file_is_evaluated_in_both_builds():
    n = defaultdict(int)
    for r in rows("study.csv"):
        n[(r["condition"], r["controller"], r["seed"])] += 1
        assert float(r["rmse_m"]) > 0
    assert set(n.values()) == {4}  # sine and trapezoid, float and fixed


def test_fixed_and_float_builds_agree_within_the_guides_bound():
    """docs/results.md: "the fixed-point build's RMSE is within 0.3 % of the float build's in every run of the
    study" (it said "the same RMSE to three digits", which 7 of the 144 pairs did not keep: up to 0.22 %)."""
    runs = defaultdict(dict)
    for r in rows("study.csv"):
        runs[(r["condition"], r["trajectory"], r["controller"], r["seed"])][r["build"]] = float(r["rmse_m"])
    assert len(runs) >= 144
    worst = max(abs(v["fixed"] / v["float"] - 1.0) for v in runs.values())
    assert worst < 0.003, worst
