"""tools/assg_tools: the Table 4 writer on synthetic results, the runner's command line
and JSON parsing, the tuner's INI writer; and one real run if the runner is built."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from assg_tools import sil_report, silrun, tune  # noqa: E402

SIL_BIN = ROOT / "build" / "host" / "assg_sil"


def _rows(rmse_mm: dict[str, dict[str, float]], fixed_factor: float = 1.01, sat_fixed: int = 0):
    """Synthetic runner results: rmse_mm[trajectory][controller], fixed = float * factor."""
    rows = []
    for t, per in rmse_mm.items():
        for c, v in per.items():
            for b, f in (("float", 1.0), ("fixed", fixed_factor)):
                rows.append(
                    {
                        "scenario": t, "controller": c, "build": b, "trajectory": t,
                        "rmse_m": v * f * 1e-3, "are_pct": v * f * 0.1, "max_abs_err_m": 3 * v * f * 1e-3,
                        "energy_j": 100.0 + v, "saturations": sat_fixed if b == "fixed" else 0,
                        "steps": 20000, "step_errors": 0, "duration_s": 20.0,
                    }
                )  # fmt: skip
    return rows


PAPER_LIKE = {
    "sinusoid": {"pid": 6.0, "fpid": 3.6, "smcpid": 2.7, "assg": 1.3},
    "trapezoid": {"pid": 6.1, "fpid": 2.6, "smcpid": 1.8, "assg": 0.9},
}
ASSG_LOSES = {
    "sinusoid": {"pid": 2.0, "fpid": 2.2, "smcpid": 1.0, "assg": 1.5},
    "trapezoid": {"pid": 6.1, "fpid": 2.6, "smcpid": 1.8, "assg": 0.9},
}


def test_table_csv_has_exactly_the_columns(tmp_path):
    rows = _rows(PAPER_LIKE)
    p = tmp_path / "table4.csv"
    sil_report.write_table_csv(rows, p)
    with open(p, newline="") as f:
        r = list(csv.reader(f))
    assert r[0] == ["trajectory", "controller", "build", "rmse_m", "are_pct", "max_abs_err_m", "energy_j"]
    assert len(r) == 1 + 16
    first = dict(zip(r[0], r[1]))
    assert first["trajectory"] == "sinusoid" and first["controller"] == "pid" and first["build"] == "float"
    assert float(first["rmse_m"]) == pytest.approx(6.0e-3)


def test_ordering_check():
    assert sil_report.paper_ordering_holds({"pid": 4, "fpid": 3, "smcpid": 2, "assg": 1})
    assert not sil_report.paper_ordering_holds({"pid": 4, "fpid": 3, "smcpid": 1, "assg": 2})
    assert not sil_report.paper_ordering_holds({"pid": 3, "fpid": 3, "smcpid": 2, "assg": 1})  # strict
    assert sil_report.ordering({"pid": 2, "fpid": 2.2, "smcpid": 1, "assg": 1.5}) == ["fpid", "pid", "assg", "smcpid"]


def test_markdown_when_assg_wins_everywhere():
    md = sil_report.render_markdown(_rows(PAPER_LIKE))
    assert "## sinusoid" in md and "## trapezoid" in md
    # ratio rows: ours and the paper's (paper sinusoid ASSG/SMCPID = 0.001345/0.002719)
    line = next(ln for ln in md.splitlines() if ln.startswith("| ASSG / SMCPID"))
    assert f"{1.3 / 2.7:.3f}" in line and f"{0.001345 / 0.002719:.3f}" in line
    line = next(ln for ln in md.splitlines() if ln.startswith("| ASSG / PID"))
    assert f"{1.3 / 6.0:.3f}" in line and f"{0.001345 / 0.006342:.3f}" in line
    assert md.count("the paper's ordering **holds**") == 4
    assert "does not beat" not in md
    assert "ASSG beats every baseline" in md
    # the paper's values appear beside ours (in mm)
    assert "6.342" in md and "0.4885" in md and "0.901" in md
    # fixed/float ratio
    assert "1.0100" in md


def test_markdown_says_plainly_when_assg_does_not_beat_a_baseline():
    md = sil_report.render_markdown(_rows(ASSG_LOSES, sat_fixed=3))
    assert "**ASSG does not beat SMCPID** on the sinusoid (float build)" in md
    assert "**ASSG does not beat SMCPID** on the sinusoid (fixed build)" in md
    assert "does not beat PID" not in md  # 1.5 < 2.0
    assert "FPID > PID > ASSG > SMCPID: the paper's ordering **does not hold**" in md
    assert "sinusoid, float build: ASSG does not have the smallest RMSE" in md
    assert "trapezoid, float build: ASSG has the smallest RMSE of the four" in md
    assert "3 arithmetic saturations" in md
    assert "ASSG beats every baseline" not in md


def test_markdown_tuning_section():
    tuning = {
        c: {"tuned": {"pid.kp": 1}, "budget": 2000, "seed": 1, "evaluations": 2000, "J_initial_file_m": 5e-3,
            "J_tuned_m": 2.2e-4, "J_fixed_m": 2.21e-4}
        for c in ("pid", "smcpid", "assg")
    }  # fmt: skip
    tuning["assg"]["gain_margin_db"] = -math.inf
    md = sil_report.render_markdown(_rows(PAPER_LIKE), tuning=tuning)
    assert "## Tuning (results/tuning.json)" in md
    assert "| PID | 1 | 2000 | 1 | 2000 | 5.0000 | 0.2200 | 0.2210 | n/a / n/a | n/a / n/a |" in md
    assert "| FPID | not tuned |" in md
    tuning["pid"]["J_tuned_parts"] = {"nominal": {"rmse_m": 4e-4, "u_hf_rms_rpm": 1.5},
                                      "slow": {"rmse_m": 9e-4, "u_hf_rms_rpm": 5.25}}
    md = sil_report.render_markdown(_rows(PAPER_LIKE), tuning=tuning)
    assert "| 0.400 / 0.900 | 1.50 / 5.25 |" in md
    assert "GM0 = -inf dB" in md and "upper bounds = nominal" in md


def test_markdown_tolerates_missing_runs():
    rows = [r for r in _rows(PAPER_LIKE) if not (r["controller"] == "fpid" and r["build"] == "fixed")]
    md = sil_report.render_markdown(rows)
    assert "n/a" in md
    assert "fixed: incomplete" in md


def test_paper_constants_are_table4():
    # Table 4 of the paper (tests/reference/README.md, Results)
    assert sil_report.PAPER_TABLE4["sinusoid"]["assg"] == (0.001345, 0.1198)
    assert sil_report.PAPER_TABLE4["trapezoid"]["pid"] == (0.006105, 0.5019)


def test_build_command_and_json_parsing(tmp_path):
    cmd = silrun.build_command(
        "build/host/assg_sil", "scenarios/sine.ini", "assg", fixed=True, csv="out.csv",
        sets={"pid.kp": 6.5, "smc.beta": 10.0}, root=tmp_path,
    )  # fmt: skip
    assert cmd[0] == str(tmp_path / "build/host/assg_sil")
    assert cmd[1:5] == ["--scenario", str(tmp_path / "scenarios/sine.ini"), "--controller", "assg"]
    assert "--fixed" in cmd
    assert cmd[cmd.index("--csv") + 1] == str(tmp_path / "out.csv")
    assert [cmd[i + 1] for i, a in enumerate(cmd) if a == "--set"] == ["pid.kp=6.5", "smc.beta=10"]
    with pytest.raises(ValueError):
        silrun.build_command("x", "y", "lqr")
    line = json.dumps({k: 1 for k in silrun.JSON_FIELDS})
    assert silrun.parse_json_line("noise\n" + line + "\n")["rmse_m"] == 1
    with pytest.raises(ValueError):
        silrun.parse_json_line('{"rmse_m": 1}')
    with pytest.raises(ValueError):
        silrun.parse_json_line("")


def test_runner_failure_raises_with_its_stderr(tmp_path):
    fake = tmp_path / "fake_sil"
    fake.write_text("#!/bin/sh\necho 'assg_sil: scen.ini:3: [scenario] seed: bad' >&2\nexit 1\n")
    fake.chmod(0o755)
    with pytest.raises(silrun.SilError) as ei:
        silrun.run(fake, "scen.ini", "pid", root=tmp_path)
    assert "exited with status 1" in str(ei.value)
    assert "[scenario] seed: bad" in str(ei.value)
    assert ei.value.returncode == 1


def test_tuner_ini_writer_keeps_comments_and_replaces_values():
    text = "; PID (SIL units).  Written by `make tune`.\n[pid]\n; the gains\nkp = 6\nki = 10\n"
    first = tune.write_ini(text, {"pid.kp": 7.25}, ["written by the tuner", "J = 1"])
    lines = first.splitlines()
    assert lines[0] == "; PID (SIL units).  Written by `make tune`."
    assert lines[1:3] == ["; tune: written by the tuner", "; tune: J = 1"]
    assert "; the gains" in lines and "kp = 7.25" in lines and "ki = 10" in lines
    # a second run replaces the old tuner header instead of stacking it
    second = tune.write_ini(first, {"pid.kp": 8}, ["again"])
    assert second.count("; tune:") == 1 and "kp = 8" in second
    assert tune.clean_description(lines[0]) == "; PID (SIL units)."
    with pytest.raises(ValueError):
        tune.write_ini(text, {"pid.kd": 1.0}, [])
    # long header lines are wrapped (libinih reads at most 200 characters a line)
    long = tune.write_ini(text, {}, ["tuned keys: " + " ".join(f"sec.key{i}" for i in range(40))])
    assert max(len(ln) for ln in long.splitlines()) <= tune.INI_LINE_MAX
    assert sum(ln.startswith("; tune:") for ln in long.splitlines()) > 2


def test_search_space_mapping_round_trips_and_respects_bounds():
    ranges = tune.ctl_param_ranges(ROOT)
    assert ranges["pid.kp"] == (0.0, 10000.0) and ranges["smc.c0"] == (1e-3, 30000.0)
    for c, space in tune.SPACES.items():
        for d in space:
            lo, hi = ranges.get(d.key, (d.lo, d.hi))  # a derived coordinate has no runner range
            assert lo <= d.lo and d.hi <= hi, (c, d.key)
        keys = [d.key for d in space]
        assert len(keys) == len(set(keys)), c
        for d in space:
            assert d.lo < d.hi
            assert d.lo <= d.x0 <= d.hi
            assert d.from_unit(d.to_unit(d.x0)) == pytest.approx(d.x0, rel=1e-5)
            assert d.from_unit(-1.0) == (0.0 if d.off else pytest.approx(d.lo)) and d.from_unit(2.0) == pytest.approx(d.hi)
            if d.log:
                assert d.hi / d.lo <= 10 ** (2 * tune.DECADES) * (1 + 1e-9)  # DECADES either side
    # ASSG tunes its SMCPID part exactly like SMCPID
    smc = {d.key: d for d in tune.SPACES["smcpid"]}
    assg = {d.key: d for d in tune.SPACES["assg"]}
    assert all(assg[k] == v for k, v in smc.items())


def test_objective_penalties():
    ok = {"scenario": "a", "rmse_m": 1e-3, "saturations": 0, "step_errors": 0}
    j, _ = tune.Objective.combine([ok, dict(ok, rmse_m=3e-3)])
    assert j == pytest.approx(2e-3)
    j, _ = tune.Objective.combine([ok, dict(ok, saturations=2)])
    assert j == pytest.approx((1e-3 + 1e-3 + tune.PENALTY_FLAG_M) / 2)
    j, info = tune.Objective.combine([ok, silrun.SilError("boom")])
    assert j == pytest.approx((1e-3 + tune.FAIL_RMSE_M) / 2) and info[1]["failed"]


def test_objective_chatter_fragility_and_fixed_checks():
    ok = {"scenario": "a", "rmse_m": 1e-3, "saturations": 0, "step_errors": 0, "u_hf_rms_rpm": 2.0}
    main = [tune.RunSpec(Path("a"), "nominal"), tune.RunSpec(Path("b"), "slow")]
    # chatter: w * u_hf is added to every run that is not a check
    j, _ = tune.Objective.combine([ok, dict(ok, rmse_m=3e-3)], main, chatter_weight=1e-4)
    assert j == pytest.approx(2e-3 + 2e-4)
    # fragility: a check of run 0 with half the sub-step; 0.05 % passes, 0.3 % costs 1000 * RMSE * 0.2 %
    runs = main + [tune.RunSpec(Path("a2"), "half", check_of=0, check="substep")]
    j, info = tune.Objective.combine([ok, ok, dict(ok, rmse_m=1.0005e-3)], runs)
    assert j == pytest.approx(1e-3) and info[0]["fragility_m"] == 0.0
    assert info[0]["substep_change"] == pytest.approx(5e-4)
    j, info = tune.Objective.combine([ok, ok, dict(ok, rmse_m=0.997e-3)], runs)
    pen = tune.FRAGILITY_SLOPE * 1e-3 * (3e-3 - tune.FRAGILITY_MAX)
    assert info[0]["fragility_m"] == pytest.approx(pen) and j == pytest.approx((2e-3 + pen) / 2)
    j, _ = tune.Objective.combine([ok, ok, silrun.SilError("boom")], runs)
    assert j == pytest.approx((2e-3 + tune.FAIL_RMSE_M) / 2)
    # fixed-build check: saturations and a fixed/float RMSE ratio outside FIXED_RMSE_TOL cost a flag each
    runs = main + [tune.RunSpec(Path("a"), "fixed", check_of=0, check="fixed", fixed=True)]
    j, info = tune.Objective.combine([ok, ok, dict(ok, rmse_m=1.001e-3)], runs)
    assert j == pytest.approx(1e-3) and info[0]["fixed_check_m"] == 0.0
    j, info = tune.Objective.combine([ok, ok, dict(ok, rmse_m=1.02e-3, saturations=3)], runs)
    assert info[0]["fixed_check_m"] == 2 * tune.PENALTY_FLAG_M


def test_objective_runs_and_plants():
    obj = tune.Objective(Path("/nonexistent/assg_sil"), "pid", ROOT / "params" / "ctl_pid.ini", ROOT)
    names = [(r.plant, r.check, r.check_of, r.fixed) for r in obj.runs]
    assert names == [("nominal", "", -1, False), ("nominal", "", -1, False), ("slow", "", -1, False),
                     ("slow", "", -1, False), ("nominal-half-substep", "substep", 0, False),
                     ("nominal-half-substep", "substep", 1, False), ("nominal-fixed-build", "fixed", 0, True)]
    slow = obj.runs[2].scenario.read_text()
    assert "[plant]\nfluid.bulk_modulus_pa = 700000000\nmechanics.mass_kg = 50\n" in slow
    half = tune.plant_substep_s(ROOT / "params" / "eha_default.ini") / 2.0
    assert f"solver.substep_max_s = {silrun.format_value(half)}" in obj.runs[4].scenario.read_text()
    # w_hf = Kv tau_m: 100 cm^3/rev over the 25 mm piston, 10 ms
    assert obj.chatter_weight == pytest.approx(100e-6 / 60 / (math.pi / 4 * 0.025**2) * 0.01)
    jobs = obj.jobs({"pid.kp": 1.0})
    assert [j.fixed for j in jobs] == [False] * 6 + [True]
    assert all(j.plant == ROOT / "params" / "eha_default.ini" for j in jobs)


# The short run below: a 10 mm, 1 Hz sine for 0.5 s with the committed PID (params/ctl_pid.ini).
# The committed PID tracks it with an RMSE of 0.40 mm (measured); the same PID without its
# integrator gives 0.98 mm, with a tenth of its kp 5.6 mm, and a controller that outputs nothing
# 6.7 mm (the sine's own RMS, 10 mm / sqrt(2), less what the start costs). Twice the measured
# value tells a controller that tracks from one that does not (the run is deterministic: seed 3).
SHORT_RUN_RMSE_M = 0.8e-3


@pytest.mark.needs_build(SIL_BIN, "sil-bin")
def test_one_short_real_run(tmp_path):
    scen = tmp_path / "short.ini"
    scen.write_text(
        "[scenario]\nname = short\nduration_s = 0.5\ncontrol_period_us = 1000\nseed = 3\n"
        "[trajectory]\nshape = sine\noffset_m = 0.25\namplitude_m = 0.01\nfrequency_hz = 1\n"
    )
    out_csv = tmp_path / "short.csv"
    res = silrun.run(SIL_BIN, scen, "pid", csv=out_csv, root=ROOT, timeout=60)
    for k in silrun.JSON_FIELDS:
        assert k in res
    assert res["scenario"] == "short" and res["controller"] == "pid" and res["build"] == "float"
    assert res["steps"] == 500 and res["step_errors"] == 0
    assert 0 <= res["rmse_m"] < SHORT_RUN_RMSE_M and math.isfinite(res["energy_j"])
    # the bound can fail: a PID that outputs nothing (all gains 0) does not pass it
    idle = silrun.run(SIL_BIN, scen, "pid", sets=["pid.kp=0", "pid.ki=0", "pid.kd=0"], root=ROOT, timeout=60)
    assert idle["rmse_m"] > 5 * SHORT_RUN_RMSE_M
    head = out_csv.read_text().splitlines()[0].split(",")
    assert head[:4] == ["t_s", "ref_m", "pos_m", "err_m"] and len(out_csv.read_text().splitlines()) == 501
