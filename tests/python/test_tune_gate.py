"""The acceptance gate (tune.Gate; docs/sil.md, "Tuning: the acceptance gate"): a tuned file
reaches the user only after runs that are neither tuning nor evaluation scenarios, on the
condition's plant and its extremes, with an oscillation test.  The committed study's drift
seed-2 ASSG file -- the one that ran the evaluation sine at 11.1 mm with 342 rpm of command
above the motor bandwidth (issue 19) -- fails it; the drift seed-1 PID file passes."""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import study, tune  # noqa: E402

SIL = ROOT / "build" / "host" / "assg_sil"
pytestmark = pytest.mark.needs_build(str(SIL), "sil-bin")
PLANT = ROOT / tune.DEFAULT_PLANT


def verdict(tmp_path, cond, controller, params):
    cfg = study.Config()
    tunes, _ = study.condition_files(ROOT, tmp_path, cond, cfg)
    gate = study.gate_for(SIL, ROOT, controller, cond, study.gate_files(ROOT, tmp_path, cond), PLANT,
                          tmp_path / "derived")
    obj = tune.Objective(SIL, controller, params, ROOT, scenarios=[str(p) for p in tunes],
                         plants=study.tuning_plants(cond, PLANT), derived_dir=tmp_path / "derived")
    _, own = obj.evaluate({}, workers=2, checks=False)
    return gate, gate.check({}, params, own)


def test_the_drift_seed2_assg_file_fails_the_gate_on_its_oscillation(tmp_path):
    gate, v = verdict(tmp_path, "drift", "assg", ROOT / "results/params/drift/seed2/ctl_assg.ini")
    assert not v["passed"]
    text = " ".join(v["reasons"])
    # the three tests each see it: chatter, error energy and a sustained oscillation in the holds
    assert "above the motor bandwidth" in text and "sustained oscillation" in text and "RMSE" in text
    # the drift's end state held from t = 0 and its corners are among the gate's runs
    names = {r["run"] for r in v["runs"]}
    assert {"gate_steps@drift-end", "gate_trapezoid@drift-end", "gate_multisine@drift-end"} <= names
    assert any(n.startswith("gate_trapezoid@corner-") for n in names)


def test_a_stable_file_of_the_same_condition_passes(tmp_path):
    _, v = verdict(tmp_path, "drift", "pid", ROOT / "results/params/drift/seed1/ctl_pid.ini")
    assert v["passed"], v["reasons"]
    assert all(r["u_hf_rms_rpm"] < tune.GATE_HF_MIN_RPM for r in v["runs"])


def test_drift_extremes_are_the_end_state_and_the_corners():
    text = "[drift]\nbulk_modulus_factor = 3:1 8:0.7\nmass_factor = 3:1 8:2\n"
    ex = dict(tune.drift_extremes(text))
    assert ex["drift-end"] == {"bulk_modulus_factor": 0.7, "mass_factor": 2.0}
    corners = [v for k, v in ex.items() if k.startswith("corner-")]
    assert sorted(map(lambda d: tuple(sorted(d.items())), corners)) == sorted([
        (("bulk_modulus_factor", 1.0), ("mass_factor", 1.0)), (("bulk_modulus_factor", 0.7), ("mass_factor", 1.0)),
        (("bulk_modulus_factor", 1.0), ("mass_factor", 2.0))])
    held = tune.with_drift_held(text, ex["drift-end"])
    assert "bulk_modulus_factor = 0:0.7" in held and "mass_factor = 0:2" in held
    # a mismatch (constant from t = 0) has no end state of its own, only corners
    assert "drift-end" not in dict(tune.drift_extremes("[drift]\nmass_factor = 0:5\n"))
    assert tune.drift_extremes("[sensor]\ndelay_s = 0.01\n") == []


def test_the_tuner_writes_the_best_candidate_that_passes_and_counts_those_turned_away(tmp_path):
    """The oscillating seed-2 file as a candidate of a drift tuning run: its J is the lowest of the
    candidates, the gate turns it away, and the result is a point that passed."""
    cond = "drift"
    tunes, _ = study.condition_files(ROOT, tmp_path, cond, study.Config())
    bad = tune.read_ini_flat(ROOT / "results/params/drift/seed2/ctl_assg.ini")
    gate = study.gate_for(SIL, ROOT, "assg", cond, study.gate_files(ROOT, tmp_path, cond), PLANT,
                          tmp_path / "derived")
    res = tune.tune_controller("assg", binary=SIL, root=ROOT, init_file=ROOT / "params" / "ctl_assg.ini",
                               plant_file=PLANT, budget=6, seed=1, workers=2, log=lambda m: None,
                               candidates={"seed2_file": bad}, scenarios=[str(p) for p in tunes],
                               plants=study.tuning_plants(cond, PLANT), derived_dir=tmp_path / "derived",
                               gate=gate, finalists=2)
    assert res["candidates_j_m"]["seed2_file"] < res["J_tuned_m"]
    rejected = {r["finalist"] for r in res["gate_rejected"]}
    assert "candidate seed2_file" in rejected
    picked = res["picked"]
    assert res["gate_verdicts"][picked]["passed"]
    # every finalist with a lower J than the one written was turned away by the gate
    lower = [k for k, j in res["finalists_j_m"].items() if j < res["finalists_j_m"][picked]]
    assert lower and all(not res["gate_verdicts"][k]["passed"] for k in lower)
    assert {r["finalist"] for r in res["gate_rejected"]} == set(lower)
