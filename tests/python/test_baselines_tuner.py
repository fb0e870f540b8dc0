"""The tuner's treatment of issue 20's baselines (tools/assg_tools/tune.py): search spaces from
the schema with plant-file starts, nested points (PID in PID_FF, ASSG in ASSG_FF, PID_FF in
ASSG_FF, PID in SMITHPID) that the runner reproduces, SMITHPID's derived loop delay, and a
small-budget tuning run of each that writes a file the runner accepts."""
import json
import math
from pathlib import Path

import pytest

from assg_tools import linear, silrun, tune

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
needs_sil = pytest.mark.needs_build(SIL, "sil-bin")
NEW = ("pid_ff", "assg_ff", "adrc", "smithpid")


def params(c):
    return tune.read_ini_flat(ROOT / "params" / f"ctl_{c}.ini")


def test_every_controller_has_its_space_nests_and_place_in_the_order():
    assert set(tune.TUNE_ORDER) == set(silrun.CONTROLLERS) == set(tune.NESTS)
    for c, smalls in tune.NESTS.items():
        for s in smalls:
            assert tune.TUNE_ORDER.index(s) < tune.TUNE_ORDER.index(c), (s, c)
    for c in NEW:
        assert [d.key for d in tune.SPACES[c]] == list(tune.schema.load().controllers[c]["tuned"])


def test_feedforward_and_b0_start_from_the_plant_file(tmp_path):
    # Kv = D / A_H, tau_m: a plant file with twice the displacement halves 1/Kv and tau_m/Kv, doubles b0
    phys = linear.read_plant_physics(ROOT / "params" / "eha_default.ini")
    kv, tau = phys.kv_mm_s_per_rpm(), phys.tau_m_s
    assert kv == pytest.approx(3.395, rel=1e-3) and tau == pytest.approx(0.01)  # FACTS.md: Kv = 3.395 mm/s per rpm
    sp = {d.key: d for d in tune.spaces_for(ROOT / "params" / "eha_default.ini")["pid_ff"]}
    assert sp["ff.k_v_rpm_per_mm_s"].x0 == pytest.approx(1 / kv, rel=5e-4)  # 4 significant digits
    assert sp["ff.k_a_rpm_per_mm_s2"].x0 == pytest.approx(tau / kv, rel=5e-4)
    assert sp["ff.k_v_rpm_per_mm_s"].lo == 0.0  # the nested point k_v = 0 is inside
    text = (ROOT / "params" / "eha_default.ini").read_text()
    key = next(x for x in text.splitlines() if x.strip().startswith("displacement"))
    name, val = key.split("=", 1)
    other = tmp_path / "p.ini"
    other.write_text(text.replace(key, f"{name}= {2 * float(val.split(';')[0])}"))
    kv2 = linear.read_plant_physics(other).kv_mm_s_per_rpm()
    assert kv2 == pytest.approx(2 * kv, rel=1e-6)
    sp2 = {d.key: d for d in tune.spaces_for(other)["adrc"]}
    assert sp2["adrc.b0_mm_s2_per_rpm"].x0 == pytest.approx(kv2 / tau, rel=5e-4)
    assert sp2["adrc.b0_mm_s2_per_rpm"].lo < kv2 / tau < sp2["adrc.b0_mm_s2_per_rpm"].hi


@pytest.mark.parametrize("small,big", [("pid", "pid_ff"), ("assg", "assg_ff"), ("pid_ff", "assg_ff"),
                                       ("pid", "smithpid")])
def test_nested_point_is_in_the_search_space(small, big):
    space = tune.SPACES[big]
    full = params(big)
    nest = tune.nested_point(small, big, params(small))
    full.update(nest)
    back = tune.derive_sets(big, {d.key: d.from_unit(x) for d, x in zip(space, tune.to_space(space, full))})
    for k, v in back.items():
        if k in nest:
            assert v == pytest.approx(nest[k], rel=1e-5, abs=1e-12), k
    for k in tune.FF_KEYS:
        if nest.get(k) == 0.0:
            assert back[k] == 0.0, k


def test_smith_delay_is_the_conditions_sensor_delay_unless_the_candidate_sets_it():
    for cond, n in (("nominal", 0), ("delay_5ms", 5), ("delay_10ms", 10), ("paper_like", 10)):
        scen = ROOT / "scenarios" / "study" / f"{cond}.ini"
        assert tune.scenario_sensor_delay_periods(scen) == n, cond
        assert tune.run_sets("smithpid", scen, {"pid.kp": 3.0}) == {"pid.kp": 3.0, tune.SMITH_DELAY: n}
        assert tune.run_sets("smithpid", scen, {tune.SMITH_DELAY: 0.0}) == {tune.SMITH_DELAY: 0.0}
        assert tune.run_sets("pid", scen, {}) == {}


def run(c, scen, sets):
    return silrun.run(SIL, scen, c, params=ROOT / "params" / f"ctl_{c}.ini", sets=sets, root=ROOT)["rmse_m"]


@needs_sil
@pytest.mark.parametrize("small,big,rel", [("pid", "pid_ff", 0.0), ("assg", "assg_ff", 0.0),
                                           ("pid_ff", "assg_ff", 1e-4), ("pid", "smithpid", 0.0)])
def test_nested_point_reproduces_the_smaller_controller(small, big, rel):
    scens = ["scenarios/tune_multisine.ini", "scenarios/tune_trapezoid.ini"]
    for scen in scens:
        a = run(small, scen, {})
        b = run(big, scen, tune.nested_point(small, big, params(small)))
        assert b == pytest.approx(a, rel=rel, abs=0.0 if rel == 0 else 1e-12), (scen, a, b)


@needs_sil
@pytest.mark.parametrize("c", NEW)
def test_a_small_budget_tuning_of_each_writes_a_file_no_worse_than_its_candidates(tmp_path, c):
    out, res = tmp_path / "out", tmp_path / "res"
    out.mkdir()
    for f in (ROOT / "params").glob("ctl_*.ini"):
        (out / f.name).write_text(f.read_text())
    rc = tune.main(["--bin", str(SIL), "--controllers", c, "--budget", "4", "--out", str(out), "--init",
                    str(ROOT / "params"), "--results", str(res), "--workers", "2", "--root", str(ROOT)])
    assert rc == 0
    rec = json.loads((res / "tuning.json").read_text())["controllers"][c]
    assert rec["J_tuned_m"] <= min(rec["candidates_j_m"].values()) * (1 + 1e-12)
    for small in tune.NESTS[c]:
        assert f"nested_{small}" in rec["candidates_j_m"], small
    assert math.isfinite(rec["J_written_file_m"])
    r = silrun.run(SIL, "scenarios/sine.ini", c, params=out / f"ctl_{c}.ini", root=ROOT)
    assert r["step_errors"] == 0


def test_assg_ff_candidates_get_assgs_gain_margin_bounds(tmp_path):
    # the feedforward is outside the loop: ASSG_FF's [adapt] bounds come from ASSG's rule at the
    # candidate's gains; without them a candidate whose gains leave the file's bounds is refused
    obj = tune.Objective(SIL, "assg_ff", ROOT / "params" / "ctl_assg_ff.ini", ROOT, derived_dir=tmp_path)
    start = {d.key: d.x0 for d in tune.SPACES["assg_ff"]}
    sets = obj.sets_for(start)
    ref = tune.Objective(SIL, "assg", ROOT / "params" / "ctl_assg_ff.ini", ROOT, derived_dir=tmp_path)
    want = ref.sets_for(start)
    for g in ("kp", "ki", "kd"):
        assert sets[f"adapt.{g}_min"] == want[f"adapt.{g}_min"] <= sets[f"pid.{g}"] <= sets[f"adapt.{g}_max"], g


@needs_sil
def test_assg_ff_hand_set_start_runs(tmp_path):
    obj = tune.Objective(SIL, "assg_ff", ROOT / "params" / "ctl_assg_ff.ini", ROOT, derived_dir=tmp_path)
    j, info = obj.evaluate({d.key: d.x0 for d in tune.SPACES["assg_ff"]}, workers=2)
    assert not any(r.get("failed") for r in info), info
    assert j < 0.01
