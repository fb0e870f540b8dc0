"""The tuner cannot lose a point it has seen: nested points of the simpler controllers
are in the search space, reproduce the simpler controller on the runner, and a tuning
run's result is never worse than any of its candidates."""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import silrun, tune  # noqa: E402

SIL = ROOT / "build" / "host" / "assg_sil"
needs_sil = pytest.mark.needs_build(str(SIL), "sil-bin")


def params(c):
    return tune.read_ini_flat(ROOT / "params" / f"ctl_{c}.ini")


@pytest.mark.parametrize("small,big", [("pid", "fpid"), ("pid", "smcpid"), ("smcpid", "assg"), ("pid", "assg")])
def test_nested_point_is_in_the_search_space(small, big):
    space = tune.SPACES[big]
    full = params(big)
    nest = tune.nested_point(small, big, params(small))
    full.update(nest)
    u = tune.to_space(space, full)
    back = tune.derive_sets(big, {d.key: d.from_unit(x) for d, x in zip(space, u)})
    for k, v in back.items():
        if k in nest:
            assert v == pytest.approx(nest[k], rel=1e-5, abs=1e-12), k
    # the switches the brief names are reached exactly
    for k in ("adapt.eta_p", "adapt.eta_i", "adapt.eta_d", "sgp.k_sg", "sgp.preview", "sgp.comp_limit_rpm",
              "sgp.pred_weight",
              "smc.k_max_rpm", "fpid.dkp_max", "fpid.dki_max", "fpid.dkd_max"):
        if nest.get(k) == 0.0:
            assert back[k] == 0.0, k


def test_ksg_interval_is_the_dead_beat_scale_of_the_plant():
    phys = tune.linear.read_plant_physics(ROOT / "params" / "eha_default.ini")
    k = 1.0 / (phys.kv_mm_s_per_rpm() * 1e-3)
    d = {x.key: x for x in tune.SPACES["assg"]}["sgp.k_sg"]
    assert d.hi == pytest.approx(k, rel=1e-2) and d.lo == -d.hi
    assert 200 < k < 400  # ~295 rpm/mm with the default file (Kv = D/A_H, T = 1 ms)


def run(c, scen, sets):
    return silrun.run(SIL, scen, c, params=ROOT / "params" / f"ctl_{c}.ini", sets=sets, root=ROOT)["rmse_m"]


@needs_sil
@pytest.mark.parametrize("small,big,rel", [("pid", "fpid", 0.0), ("pid", "smcpid", 1e-4), ("smcpid", "assg", 0.0),
                                           ("pid", "assg", 1e-4)])
def test_nested_point_reproduces_the_smaller_controller(small, big, rel):
    # FPID with its corrections off is PID exactly; SMCPID without switching term is PID within 1e-4;
    # ASSG with its adaptation, compensation and prediction off (pred_weight 0) is SMCPID exactly
    for scen in ("scenarios/tune_multisine.ini", "scenarios/tune_trapezoid.ini"):
        a = run(small, scen, {})
        b = run(big, scen, tune.nested_point(small, big, params(small)))
        assert b == pytest.approx(a, rel=rel, abs=0.0 if rel == 0 else 1e-12), (scen, a, b)


@needs_sil
def test_tuning_run_is_never_worse_than_its_candidates(tmp_path):
    # a tiny budget from a bad start: the result must still be the incumbent file or better
    log = []
    res = tune.tune_controller("pid", binary=SIL, root=ROOT, init_file=ROOT / "params" / "ctl_pid.ini",
                               plant_file=ROOT / "params" / "eha_default.ini", budget=8, seed=3, workers=2,
                               log=log.append, candidates={"bad": {"pid.kp": 0.5, "pid.ki": 1.0}})
    assert res["J_tuned_m"] <= min(res["candidates_j_m"].values()) * (1 + 1e-12)
    assert res["evaluations"] == len(res["candidates_j_m"]) + 8
    assert res["stop"] in ("budget", "plateau", "converged")
    assert any("candidates" in line for line in log)


def test_budget_grows_with_the_dimension():
    assert tune.budget_for(19) > tune.budget_for(9) > tune.budget_for(5)


def test_cma_search_stops_on_a_plateau_and_keeps_the_start_if_nothing_beats_it():
    calls = []

    def flat(us):
        calls.append(len(us))
        return [1.0 for _ in us]

    r = tune.cma_search(flat, np.full(3, 0.5), 0.5, 10_000, seed=1)
    assert r["stop"] == "plateau" and r["best_j"] == 0.5 and np.all(r["best_u"] == 0.5)
    assert sum(calls) == r["evaluations"] < 10_000

    def bowl(us):
        return [float(np.sum((np.asarray(u) - 0.3) ** 2)) for u in us]

    r1 = tune.cma_search(bowl, np.full(4, 0.8), 1.0, 600, seed=7)
    r2 = tune.cma_search(bowl, np.full(4, 0.8), 1.0, 600, seed=7)
    assert r1["best_j"] < 1e-3 and r1["best_j"] == r2["best_j"]  # converges, and a seed repeats exactly


def test_derived_scenarios_are_never_read_half_written(tmp_path):
    """The study's parallel tuning runs derive the same scenario file in one folder while SIL runners
    read it; a reader must always find it whole.  (Written in place, a runner read a truncated copy
    under load and failed: "missing [scenario] duration_s", a run that cost 10 m in J.)  The writers
    alternate two versions of the file (the plant's comment differs), so that every call replaces it."""
    import threading

    src = tmp_path / "sc" / "base.ini"
    src.parent.mkdir()
    src.write_text("[scenario]\nduration_s = 12\n" + "; padding\n" * 2000, encoding="utf-8")
    over = {"bulk_modulus_pa": 1.0e9, "mass_kg": 50.0}
    plants = [tune.TunePlant("slow", over, "version a"), tune.TunePlant("slow", over, "version b")]
    derived = tmp_path / "derived"
    paths = {tune.scenario_on_plant(src, p, derived) for p in plants}
    assert len(paths) == 1
    path = paths.pop()
    wholes = set()
    for p in plants:
        tune.scenario_on_plant(src, p, derived)
        wholes.add(path.read_text(encoding="utf-8"))
    assert len(wholes) == 2
    bad: list[int] = []
    reads = [0]
    stop = threading.Event()

    def write(k: int) -> None:
        for i in range(200):
            tune.scenario_on_plant(src, plants[(i + k) % 2], derived)

    def read() -> None:
        while not stop.is_set():
            reads[0] += 1
            if path.read_text(encoding="utf-8") not in wholes:
                bad.append(1)

    readers = [threading.Thread(target=read) for _ in range(2)]
    writers = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    for t in readers + writers:
        t.start()
    for t in writers:
        t.join()
    stop.set()
    for t in readers:
        t.join()
    assert reads[0] > 0
    assert not bad, f"{len(bad)} of {reads[0]} reads found the derived scenario half written"
    assert sorted(q.name for q in derived.iterdir()) == [path.name], "a temporary file was left behind"
