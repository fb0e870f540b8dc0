"""ASSG's adaptation bounds come from the condition's plant (issue 19, item 3): its delay, its
drift's extremes and its mismatch, the three gains scaled together, the worst plant deciding."""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import linear, study, tune  # noqa: E402

SIL = ROOT / "build" / "host" / "assg_sil"
PLANT = ROOT / tune.DEFAULT_PLANT


def objective(tmp_path, cond):
    tunes, _ = study.condition_files(ROOT, tmp_path, cond, study.Config())
    return tune.Objective(SIL, "assg", ROOT / "params" / "ctl_assg.ini", ROOT, scenarios=[str(p) for p in tunes],
                          plants=study.tuning_plants(cond, PLANT), derived_dir=tmp_path / "derived")


def test_the_bound_plants_are_the_conditions_own(tmp_path):
    phys = linear.read_plant_physics(PLANT)
    drift = dict(objective(tmp_path, "drift").bound_plants)
    # t = 0, the end state (bulk modulus x 0.7, mass x 2) and the two corners; delay one period
    assert len(drift) == 4 and all(p.delay_s == pytest.approx(1e-3) for p in drift.values())
    end = drift["tune_multisine:drift-end"]
    ref = linear.read_plant_physics(PLANT, {"fluid.bulk_modulus_pa": str(phys.beta_pa * 0.7),
                                            "mechanics.mass_kg": str(phys.mass_kg * 2)}).linearise(1e-3)
    assert end.wh_rad_s == pytest.approx(ref.wh_rad_s, rel=1e-12) and end.wh_rad_s < drift["tune_multisine:t0"].wh_rad_s
    (delay,) = [p for _, p in objective(tmp_path, "delay_10ms").bound_plants]
    assert delay.delay_s == pytest.approx(0.011)  # one control period + the 10 ms sensor delay
    paper = objective(tmp_path, "paper_like").bound_plants
    assert len(paper) == 8 and {round(p.tau_m_s / phys.tau_m_s, 6) for _, p in paper} == {1.0, 2.0}


def test_the_three_gains_scale_together_and_the_worst_plant_decides(tmp_path):
    ctrl = linear.CtrlLin(kp=20.0, ki=40.0, kd=0.05, tau_d=0.003)
    obj = objective(tmp_path, "drift")
    b = tune.joint_bounds(obj.bound_plants, ctrl)
    a = b.factors[0]
    assert b.factors == (a, a, a) and 1.0 < a < 10.0
    for name in ("kp", "ki", "kd"):
        k0 = getattr(ctrl, name)
        assert b.__getattribute__(name)[1] == pytest.approx(k0 * a, rel=1e-5)
    # at a* the worst plant's gain margin is the 3 dB target, every other plant has more
    w = linear.default_grid()
    c = ctrl.scaled("kp", a).scaled("ki", a).scaled("kd", a)
    gms = [linear.gain_margin_db(p.freqresp(w) * c.freqresp(w), w) for _, p in obj.bound_plants]
    assert min(gms) == pytest.approx(linear.GM_TARGET_DB, abs=0.02)
    # the same rule on the nominal plant alone allows more: the condition's extremes are tighter
    nominal_only = tune.joint_bounds([obj.bound_plants[0]], ctrl)
    assert nominal_only.factors[0] > a
    # the C(s) of the three gains scaled together is a times the PID part (the SMC part is off here)
    assert np.allclose(c.freqresp(w), a * ctrl.freqresp(w))


def test_under_a_delay_the_bounds_follow_the_delayed_plant(tmp_path):
    p = tune.read_ini_flat(ROOT / "params" / "ctl_assg.ini")
    p.update({"pid.kp": 10.0, "pid.ki": 20.0, "pid.kd": 0.025, "loop.d_tau_s": 0.003, "smc.k_max_rpm": 0.0})
    nominal = objective(tmp_path, "nominal").assg_bounds(p)
    delayed = objective(tmp_path, "delay_10ms").assg_bounds(p)
    assert delayed.gm0_db < nominal.gm0_db
    assert delayed.kp[1] < nominal.kp[1]


def reference_bounds(plants, ctrl, target_db=linear.GM_TARGET_DB, a_max=10.0):
    """The rule written out directly: every plant at every factor (poles with np.polymul), the
    bisection of linear.bisect_factor, the bounds rounded as tune.joint_bounds documents."""
    w = linear.default_grid()

    def stable(p, c):
        npl, dpl = p.rational()
        nc, dc = c.rational()
        nd, dd = linear.pade_delay(p.delay_s)
        num = np.trim_zeros(np.polymul(np.polymul(npl, nc), nd), "f")
        den = np.trim_zeros(np.polymul(np.polymul(dpl, dc), dd), "f")
        while len(num) > 1 and len(den) > 1 and num[-1] == 0.0 and den[-1] == 0.0:
            num, den = num[:-1], den[:-1]
        return bool(np.all(np.roots(np.polyadd(den, num)).real < 0.0))

    def gm(f):
        c = ctrl.scaled("kp", f).scaled("ki", f).scaled("kd", f)
        if not all(stable(p, c) for _, p in plants):
            return -np.inf
        return min(linear.gain_margin_db(p.freqresp(w) * c.freqresp(w), w) for _, p in plants)

    gm0 = gm(1.0)
    a = 1.0 if not gm0 > target_db else linear.bisect_factor(gm, target_db, a_max, rel_tol=1e-3)
    out = [gm0]
    for name in ("kp", "ki", "kd"):
        k0 = getattr(ctrl, name)
        out += [min(linear._round_sig(k0 / 2.0, 6, "up"), k0),
                max(linear._round_sig(min(k0 * a, linear.GAIN_RANGE[name]), 6, "down"), k0)]
    return out + [a]


@pytest.mark.parametrize("cond", ["drift", "paper_like"])
def test_the_cheaper_bounds_are_the_rule_exactly_and_compute_the_plants_once(tmp_path, monkeypatch, cond):
    """The Objective's bounds (the plants' responses kept, a factor stopped at the first plant below
    the target) equal the rule evaluated on every plant at every factor, on candidates around the
    a PD-like point (most with a* > 1) and farther away; and each plant's frequency response is computed
    once per Objective, not once per candidate (issue 19, item 6: the bounds were the largest cost)."""
    obj = objective(tmp_path, cond)
    smc = tune.nested_point("smcpid", "assg", tune.read_ini_flat(ROOT / "params" / "ctl_smcpid.ini"))
    rng = np.random.default_rng(3)
    calls = []
    real = linear.PlantLin.freqresp
    monkeypatch.setattr(linear.PlantLin, "freqresp", lambda self, w: calls.append(self) or real(self, w))
    above = 0
    for k in range(12):
        # a PD-like point (a* from 1 to 10 on these plants) scaled, and farther away
        f = float(np.exp(rng.normal(-0.7, 0.4) if k < 8 else rng.normal(0, 1.0)))
        g = {"pid.kp": 20.0 * f, "pid.ki": 40.0 * f, "pid.kd": 0.05 * f, "loop.d_tau_s": 0.003}
        b = obj.assg_bounds({**smc, **g})
        ctrl = linear.ctrl_from_params({**obj.base, **smc, **g}, with_smc=True)
        monkeypatch.setattr(linear.PlantLin, "freqresp", real)
        ref = reference_bounds(obj.bound_plants, ctrl)
        monkeypatch.setattr(linear.PlantLin, "freqresp", lambda self, w: calls.append(self) or real(self, w))
        assert [b.gm0_db, *b.kp, *b.ki, *b.kd, b.factors[0]] == ref, (k, g)
        above += b.factors[0] > 1.0
    assert above >= 2
    assert len(calls) == len(obj.bound_plants), len(calls)
