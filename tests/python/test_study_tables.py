"""The study's controller list follows the runner and the schema, and its tables cope with eight
controllers and with cells that did not converge or gave no file (issue 19, item 2).  Fast: the
report functions on made-up rows; nothing runs."""
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import silrun, study, tune  # noqa: E402

EIGHT = ("pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid")
NESTS8 = {**tune.NESTS, "pid_ff": ("pid",), "assg_ff": ("assg", "pid_ff"), "adrc": (), "smithpid": ("pid",)}


def eight(monkeypatch):
    # the runner and the schema as the baselines issue will have them (spaces: any non-empty tuple)
    monkeypatch.setattr(silrun, "CONTROLLERS", tuple(reversed(EIGHT)))
    monkeypatch.setattr(tune, "SPACES", {c: tune.SPACES.get(c, tune.SPACES["pid"]) for c in EIGHT})
    monkeypatch.setattr(tune, "NESTS", NESTS8)


def test_the_study_tunes_what_the_runner_and_the_schema_have_each_after_what_it_contains(monkeypatch):
    assert sorted(study.study_controllers()) == sorted(silrun.CONTROLLERS)  # the eight since issue 20
    assert study.Config().controllers == study.study_controllers()
    eight(monkeypatch)
    order = study.study_controllers()
    assert sorted(order) == sorted(EIGHT)
    for c in order:
        for small in NESTS8[c]:
            assert order.index(small) < order.index(c), (small, c, order)
    # a controller of the runner without a search space in the schema is not tuned
    monkeypatch.setattr(tune, "SPACES", {c: v for c, v in tune.SPACES.items() if c != "adrc"})
    assert "adrc" not in study.study_controllers()


def made_up(cfg, rmse, gave_no_file=()):
    """study.csv rows and tuning records: RMSE rmse[c] * (1 + seed / 100) on both trajectories."""
    rows, tuning = [], {}
    for cond in cfg.conditions:
        for c in cfg.controllers:
            for s in cfg.seeds:
                if c in gave_no_file:
                    continue
                tuning[(cond, c, s)] = {"J_tuned_m": rmse[c] * (1 + s / 100), "best_origin": "ipop-cma-es",
                                        "evaluations": 100, "stop": "converged", "wall_s": 1.0,
                                        "params_file": f"params/{cond}/seed{s}/ctl_{c}.ini"}
                for traj in study.EVAL:
                    for b in silrun.BUILDS:
                        rows.append({"condition": cond, "trajectory": traj, "controller": c, "build": b, "seed": s,
                                     "rmse_m": rmse[c] * (1 + s / 100), "are_pct": 0.1, "max_abs_err_m": 1e-3,
                                     "energy_j": 1.0, "u_hf_rms_rpm": 1.0})
    return rows, tuning


def test_the_report_has_eight_columns_a_flash_verdict_and_marks_what_did_not_converge(monkeypatch):
    eight(monkeypatch)
    cfg = study.Config(conditions=("nominal", "delay_10ms"), seeds=(1, 2, 3))
    assert len(cfg.controllers) == 8
    rmse = {c: 1e-3 * (1 + 0.1 * i) for i, c in enumerate(EIGHT)}
    rmse["adrc"] = 0.4e-3  # ahead of every other, the same on every seed: a margin whose interval excludes 1
    rows, tuning = made_up(cfg, rmse, gave_no_file=("smithpid",))
    cells = {(cond, c): {"seed_spread": 0.0, "raises": 0, "per_param": 300, "converged": True, "gate_rejected": 0,
                         "failed_seeds": []} for cond in cfg.conditions for c in cfg.controllers}
    cells[("delay_10ms", "assg_ff")].update(seed_spread=0.05, converged=False, raises=1, per_param=600)
    cells[("nominal", "smithpid")].update(gate_rejected=7)
    cells[("delay_10ms", "adrc")].update(failed_seeds=[3])  # one seed's tuning failed: the winner is not converged
    for s in cfg.seeds:  # a cell whose seeds spread by 5 %
        tuning[("delay_10ms", "assg_ff", s)]["J_tuned_m"] = 1e-3 * (1 + 0.05 * (s - 1) / 2)
    md = study.report(cfg, rows, [], [], [], tuning, 10.0, "here", cells, {}, run=("r1", "0" * 64))
    header = [ln for ln in md.splitlines() if ln.startswith("| condition | PID |")]
    assert header and all(ln.count("|") == 8 + 3 for ln in header), header
    for c in EIGHT:
        assert f"| {study.label(c)} |" in md or f" {study.label(c)} " in md, c
    flash = md.split("## The controller to flash, per condition", 1)[1].split("\n## ", 1)[0]
    for cond in cfg.conditions:
        line = [ln for ln in flash.splitlines() if ln.startswith(f"- **{cond}**")]
        assert line and "flash **ADRC** (ahead of" in line[0], line
        # a choice resting on a cell that did not converge says so, the other does not
        assert ("**provisional**: the tuning of ADRC did not converge" in line[0]) == (cond == "delay_10ms"), line
    conv = md.split("## Convergence of the tuning", 1)[1].split("\n## ", 1)[0]
    rows_c = [ln for ln in conv.splitlines() if ln.startswith("| nominal |") or ln.startswith("| delay_10ms |")]
    assert len(rows_c) == 2 * 8
    bad = [ln for ln in rows_c if ln.endswith("**not converged** |")]
    assert {ln.split("|")[1].strip() + "/" + ln.split("|")[2].strip() for ln in bad} == {
        "delay_10ms/ASSG+FF", "nominal/Smith PID", "delay_10ms/Smith PID", "delay_10ms/ADRC"}
    assert any("no file passed the gate | | | | 7 |" in ln for ln in bad)
    assert "Provenance: run r1, inputs sha256 " + "0" * 64 in md
    # the nesting section lists every nesting of tune.NESTS, with its tolerance
    for big, smalls in NESTS8.items():
        for small in smalls:
            if big != "smithpid":
                assert f"J({study.label(big)}) = " in md and f"J({study.label(small)}) = " in md
    assert math.isclose(study.nest_tol("pid_ff", "pid"), study.NEST_TOL_EXACT)
