"""tools/assg_tools/linear.py: the gain margin against independent computations,
the 3 dB bisection, and the linearised plant read from params/eha_default.ini."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize, signal

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from assg_tools import linear  # noqa: E402


def _gm_by_roots(num, den):
    """Independent gain margin of num/den (no delay): phase crossovers are the positive
    real roots of Im(L(jw)) = 0, i.e. of Im(num(jw) conj(den(jw))); |L| there from
    scipy.signal.freqresp."""
    # N(jw) conj(D(jw)) as a polynomial in w with complex coefficients
    def poly_jw(p):
        n = len(p) - 1
        return np.array([c * (1j) ** (n - i) for i, c in enumerate(p)])

    nj, dj = poly_jw(num), poly_jw(den)
    # conj(D(jw)) for real w: conjugate the coefficients
    prod = np.polymul(nj, np.conj(dj))
    roots = np.roots(np.imag(prod))
    ws = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 1e-9)
    sys_ = signal.TransferFunction(num, den)
    gms = []
    for w in ws:
        _, h = signal.freqresp(sys_, [w])
        if np.real(h[0]) < 0:  # a -180 deg crossing, not a 0 deg one
            gms.append(-20 * math.log10(abs(h[0])))
    return min(gms)


@pytest.mark.parametrize("k", [0.5, 1.5, 3.0, 9.0])
def test_gain_margin_of_textbook_loop_matches_root_finding(k):
    # L = k / (s (s + 1) (s + 2)): crossover at sqrt(2), GM = 20 log10(6 / k)
    num, den = [k], np.polymul([1, 0], np.polymul([1, 1], [1, 2]))
    w = np.logspace(-3, 3, 20001)
    _, h = signal.freqresp(signal.TransferFunction(num, den), w)
    gm = linear.gain_margin_db(h, w)
    assert gm == pytest.approx(_gm_by_roots(num, den), abs=1e-3)
    assert gm == pytest.approx(20 * math.log10(6 / k), abs=1e-3)


def test_gain_margin_of_a_higher_order_loop_matches_root_finding():
    # PID-like zeros, a lightly damped mode and a lag: several phase crossings possible
    num = np.polymul([0.05, 6.0, 10.0], [3.4 * 500.0**2])
    den = np.polymul(np.polymul([1, 0, 0], [0.01, 1]), [1, 2 * 0.17 * 500, 500.0**2])
    w = np.logspace(-2, 5, 40001)
    _, h = signal.freqresp(signal.TransferFunction(num, den), w)
    assert linear.gain_margin_db(h, w) == pytest.approx(_gm_by_roots(num, den), abs=2e-3)


def test_gain_margin_with_delay_matches_brentq_on_the_exact_phase():
    # L = k e^(-sT) / (s (tau s + 1)); phase = -90 - atan(w tau) - w T (rad->deg)
    k, tau, T = 20.0, 0.01, 0.001
    def L(w):
        s = 1j * np.asarray(w)
        return k * np.exp(-s * T) / (s * (tau * s + 1))
    def phase(w): return -math.pi / 2 - math.atan(w * tau) - w * T + math.pi  # zero at -180 deg
    wpc = optimize.brentq(phase, 1.0, 1e4, xtol=1e-12)
    gm_exact = -20 * math.log10(abs(L(wpc)))
    w = linear.default_grid()
    assert linear.gain_margin_db(L, w) == pytest.approx(gm_exact, abs=2e-3)


def test_gain_margin_is_negative_for_an_unstable_loop_and_inf_without_crossover():
    num, den = [12.0], np.polymul([1, 0], np.polymul([1, 1], [1, 2]))
    w = np.logspace(-3, 3, 20001)
    _, h = signal.freqresp(signal.TransferFunction(num, den), w)
    assert linear.gain_margin_db(h, w) == pytest.approx(20 * math.log10(6 / 12), abs=1e-3)
    _, h1 = signal.freqresp(signal.TransferFunction([1.0], [1.0, 1.0]), w)
    assert linear.gain_margin_db(h1, w) == math.inf


def test_pade_delay_matches_exp_at_low_frequency():
    num, den = linear.pade_delay(1e-3, 4)
    w = np.array([1.0, 100.0, 1000.0])
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert np.allclose(h, np.exp(-1j * w * 1e-3), atol=1e-6)


def test_plant_from_default_file():
    phys = linear.read_plant_physics(ROOT / "params" / "eha_default.ini")
    # 100 cc/rev over a 25 mm piston: 3.395 mm/s per rpm
    assert phys.kv_mm_s_per_rpm() == pytest.approx(3.395, abs=1e-3)
    wh, zeta = phys.hydraulic_mode()
    # independent model of eqs 1-4: mode at -93 +- 538j 1/s, about 86 Hz (tests/reference/README.md, Plant)
    lam = -zeta * wh + 1j * wh * math.sqrt(1 - zeta**2)
    assert lam.real == pytest.approx(-93, abs=2)
    assert lam.imag == pytest.approx(538, abs=3)
    assert wh == pytest.approx(phys.wh_formula(), rel=0.02)
    pl = phys.linearise()
    assert pl.tau_m_s == 0.01 and pl.delay_s == 1e-3


def test_stability_agrees_with_the_gain_margin_sign():
    pl = linear.plant_from_ini(ROOT / "params" / "eha_default.ini")
    c = linear.CtrlLin(kp=6, ki=10, kd=0.05, tau_d=0.003)
    assert linear.is_stable(pl, c)
    gm = linear.loop_gain_margin_db(pl, c)
    assert 0 < gm < 60
    big = c.scaled("all", 10 ** (gm / 20) * 1.02)  # a pure loop-gain scale past the margin
    assert not linear.is_stable(pl, big)
    assert linear.loop_gain_margin_db(pl, big) == -math.inf


def test_pure_gain_scale_bisection_matches_the_closed_form():
    # a P controller: scaling kp is a pure loop-gain scale, so a* = 10^((GM0 - 3)/20)
    pl = linear.plant_from_ini(ROOT / "params" / "eha_default.ini")
    c = linear.CtrlLin(kp=2.0, ki=0.0, kd=0.0, tau_d=0.003)
    gm0 = linear.loop_gain_margin_db(pl, c)
    b = linear.adaptation_bounds(pl, c, a_max=1e3)
    assert b.factors[0] == pytest.approx(10 ** ((gm0 - 3.0) / 20), rel=1e-4)


@pytest.mark.parametrize("smc", [False, True])
def test_bisection_bounds_give_exactly_3_db(smc):
    pl = linear.plant_from_ini(ROOT / "params" / "eha_default.ini")
    c = linear.CtrlLin(kp=6, ki=10, kd=0.05, tau_d=0.003)
    if smc:
        c = linear.CtrlLin(kp=6, ki=10, kd=0.05, tau_d=0.003, c1=20, c0=100, k_max=5, beta=10)
    b = linear.adaptation_bounds(pl, c, a_max=1e3)
    assert b.gm0_db > 3.0
    for name, (lo, hi), a in zip(("kp", "ki", "kd"), (b.kp, b.ki, b.kd), b.factors):
        k0 = getattr(c, name)
        assert lo == pytest.approx(k0 / 2)
        assert hi <= k0 * a + 1e-12
        assert 1.0 < a < 1e3
        gm_at = linear.loop_gain_margin_db(pl, c.scaled(name, a))
        gm_past = linear.loop_gain_margin_db(pl, c.scaled(name, a * 1.001))
        assert gm_at > 3.0 - 0.01
        assert gm_past < 3.0
        if name in ("kp", "kd"):
            # these move the phase crossover: the bound sits exactly at 3 dB
            assert gm_at == pytest.approx(3.0, abs=0.01)
        else:
            # ki alone: a new low-frequency crossover with |L| > 1 appears (the loop
            # becomes conditionally stable), the margin jumps below 3 dB
            w = linear.default_grid()
            pcs = linear.phase_crossovers(w, linear.loop_freqresp(pl, c.scaled(name, a * 1.001), w))
            assert any(m > 1.0 for _, m in pcs)


def test_bounds_collapse_to_k0_when_the_nominal_margin_is_below_3_db():
    pl = linear.plant_from_ini(ROOT / "params" / "eha_default.ini")
    c = linear.CtrlLin(kp=6, ki=10, kd=0.05, tau_d=0.003)
    gm = linear.loop_gain_margin_db(pl, c)
    tight = c.scaled("all", 10 ** ((gm - 2.0) / 20))  # a pure loop-gain scale: GM0 = 2 dB
    b = linear.adaptation_bounds(pl, tight)
    assert b.gm0_db == pytest.approx(2.0, abs=0.01)
    assert b.kp == (pytest.approx(tight.kp / 2), tight.kp)
    assert b.ki[1] == tight.ki and b.kd[1] == tight.kd
    assert b.factors == (1.0, 1.0, 1.0)
