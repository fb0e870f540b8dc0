"""The linearised EHA position loop and the 3 dB gain-margin rule (docs/controller.md,
"Robust checking"; the formulas are in docs/sil.md, "The gain-margin rule").

Plant, from the motor speed command u [rpm] to the piston position y [mm]:

    G(s) = Kv / (s (tau_m s + 1)) * wh^2 / (s^2 + 2 zeta wh s + wh^2) * e^(-s T)

- Kv = D / A_H [mm/s per rpm]: the pump displacement D over the head-side piston area
  (100 cc/rev, 25 mm piston: 3.395 mm/s per rpm);
- tau_m: the motor speed servo's time constant ([motor] time_constant_s);
- wh, zeta: the hydraulic mode at mid-stroke with the valves closed.  wh is the
  two-chamber stiffness over the mass,

      wh^2 = beta / m * (A_H^2 / V_H + A_R^2 / V_R),
      V_H = V_0H + A_H * stroke / 2,   V_R = V_0R + A_R * stroke / 2,

  and zeta follows from the complex eigenvalue pair of the linearised 3-state model
  (v, p_H, p_R) of eqs. 1, 2 and 4, with the viscous friction b and the cross-port
  leakage C_i + k_leak (the pump leaks between the ports, eq. 4):

      m v'            = A_H p_H - A_R p_R - b v
      (V_H/beta) p_H' = -A_H v - (C_i + k_leak)(p_H - p_R)
      (V_R/beta) p_R' = +A_R v + (C_i + k_leak)(p_H - p_R)

  (|lambda| of that pair is within 2 % of the wh above: friction and leakage shift it
  a little; wh is taken as |lambda| and zeta = -Re(lambda) / |lambda|: with the
  default file -92.9 +- 538.2j 1/s, 86.9 Hz, zeta 0.17);
- e^(-sT): the control period's sample-and-hold, taken as a full period T of delay
  (conservative: the zero-order hold alone is about T/2), exact on the frequency grid.

Controllers, from the error e [mm] to u [rpm] (the derivative is low-passed with
d_tau, as in lib/assg/src/ctl_common.c; the reference weight of the derivative does
not enter the loop transfer function):

    PID:            C(s) = kp + ki/s + kd s/(tau_d s + 1)
    SMCPID / ASPID  C(s) = PID + (k_max/beta) (s/(tau_d s + 1) + c1 + c0/s)
    inside the boundary layer |S| < beta, where k_max sat(S/beta) = (k_max/beta) S.

Gain margin: on a dense log frequency grid, every phase crossover (where the unwrapped
phase of L(jw) passes -180 deg + k 360 deg) is located by linear interpolation in
log w; the margin there is -20 log10 |L|.  gain_margin_db returns the smallest one
(negative if |L| > 1 at some crossover, i.e. the loop is unstable or only
conditionally stable: such a loop fails the 3 dB rule); +inf if the phase never
crosses.  loop_gain_margin_db also checks the closed-loop poles and returns -inf for
an unstable loop.

The 3 dB rule: for each of kp, ki, kd scaled alone by a factor a >= 1 (the other
two nominal), the upper adaptation bound is k0 * a*, where a* is the factor at which
the gain margin of the scaled loop falls to 3 dB: continuously to exactly 3 dB when
the gain moves the phase crossover (kp, kd), or by a jump when the scaling creates a
new phase crossover with |L| > 1 (ki alone: the phase dips below -180 deg at low
frequency once ki/kp outgrows the loop's lags, and the loop becomes only
conditionally stable, then unstable).  a* is found by a log-grid scan (steps of
1.25) for the first factor at or below 3 dB, then bisection to 1e-4 relative.  The
closed form k0 10^((GM0 - 3)/20) is exact only for a pure loop-gain scale (kp of a
P controller); scaling one gain of a PID is not one, hence the bisection.  a* is
capped at a_max = 10 (one decade).  The lower bound is k0/2.  If the nominal loop
already has GM0 <= 3 dB, or is unstable, every upper bound is k0.  Stability comes
from the closed-loop poles with a 4th-order Pade approximant of the delay.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
GM_TARGET_DB = 3.0

#: default frequency grid [rad/s]: 1e-2 .. 1e5, 10 001 points (about 1 430 per decade)
W_MIN, W_MAX, W_POINTS = 1e-2, 1e5, 10_001


def default_grid() -> np.ndarray:
    return np.logspace(math.log10(W_MIN), math.log10(W_MAX), W_POINTS)


# --------------------------------------------------------------------------- plant
@dataclass(frozen=True)
class PlantLin:
    """The linearised plant (units: mm, rpm, s)."""

    kv_mm_s_per_rpm: float
    tau_m_s: float
    wh_rad_s: float
    zeta: float
    delay_s: float = 1e-3

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w, dtype=float)
        g = self.kv_mm_s_per_rpm / (s * (self.tau_m_s * s + 1.0))
        g = g * self.wh_rad_s**2 / (s**2 + 2.0 * self.zeta * self.wh_rad_s * s + self.wh_rad_s**2)
        return g * np.exp(-s * self.delay_s)

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """num, den of G without the delay (polynomials in s, highest power first)."""
        num = np.array([self.kv_mm_s_per_rpm * self.wh_rad_s**2])
        den = np.polymul([self.tau_m_s, 1.0, 0.0], [1.0, 2.0 * self.zeta * self.wh_rad_s, self.wh_rad_s**2])
        return num, den


@dataclass(frozen=True)
class PlantPhysics:
    """What the linearisation reads from a plant parameter file (SI units)."""

    piston_d_m: float
    rod_d_m: float
    stroke_m: float
    v0_head_m3: float
    v0_rod_m3: float
    leak_cyl: float
    leak_pump: float
    mass_kg: float
    viscous: float
    beta_pa: float
    disp_m3_per_rev: float
    tau_m_s: float

    @property
    def area_head(self) -> float:
        return math.pi / 4.0 * self.piston_d_m**2

    @property
    def area_rod(self) -> float:
        return self.area_head - math.pi / 4.0 * self.rod_d_m**2

    def volumes_mid(self) -> tuple[float, float]:
        """Chamber volumes at mid-stroke [m^3] (head, rod)."""
        y = self.stroke_m / 2.0
        return self.v0_head_m3 + self.area_head * y, self.v0_rod_m3 + self.area_rod * (self.stroke_m - y)

    def wh_formula(self) -> float:
        """wh = sqrt(beta/m (A_H^2/V_H + A_R^2/V_R)) [rad/s]."""
        vh, vr = self.volumes_mid()
        k = self.beta_pa * (self.area_head**2 / vh + self.area_rod**2 / vr)
        return math.sqrt(k / self.mass_kg)

    def state_matrix(self) -> np.ndarray:
        """The 3-state (v, p_H, p_R) model with the valves closed (see the module doc)."""
        vh, vr = self.volumes_mid()
        ah, ar, m, b, be = self.area_head, self.area_rod, self.mass_kg, self.viscous, self.beta_pa
        c = self.leak_cyl + self.leak_pump
        return np.array(
            [
                [-b / m, ah / m, -ar / m],
                [-be / vh * ah, -be / vh * c, be / vh * c],
                [be / vr * ar, be / vr * c, -be / vr * c],
            ]
        )

    def hydraulic_mode(self) -> tuple[float, float]:
        """(wh [rad/s], zeta) from the complex eigenvalue pair of state_matrix()."""
        lam = np.linalg.eigvals(self.state_matrix())
        cpx = [x for x in lam if abs(x.imag) > 1e-9 * abs(x)]
        if not cpx:
            raise ValueError("the hydraulic mode is not oscillatory for these parameters")
        x = max(cpx, key=lambda z: z.imag)
        wn = abs(x)
        return float(wn), float(-x.real / wn)

    def kv_mm_s_per_rpm(self) -> float:
        """Piston speed per motor speed, D / A_H, in mm/s per rpm."""
        return self.disp_m3_per_rev / self.area_head * 1e3 / 60.0

    def linearise(self, delay_s: float = 1e-3) -> PlantLin:
        wh, zeta = self.hydraulic_mode()
        return PlantLin(self.kv_mm_s_per_rpm(), self.tau_m_s, wh, zeta, delay_s)


def _num(cp: Mapping[str, Mapping[str, str]], sec: str, key: str) -> float:
    try:
        return float(cp[sec][key])
    except KeyError:
        raise ValueError(f"plant file: [{sec}] {key}: missing") from None
    except ValueError as exc:
        raise ValueError(f"plant file: [{sec}] {key}: {exc}") from None


def read_plant_physics(path: str | Path, overrides: dict[str, str] | None = None) -> PlantPhysics:
    """Read params/eha_default.ini (units as named by the keys; 'section.key' overrides); the
    file by the runner's rules (ini_text.read_ini)."""
    from .ini_text import read_ini

    cp = read_ini(path)
    for k, v in (overrides or {}).items():
        sec, key = k.split(".", 1)
        cp.setdefault(sec, {})[key] = str(v)
    return PlantPhysics(
        piston_d_m=_num(cp, "cylinder", "piston_diameter_m"),
        rod_d_m=_num(cp, "cylinder", "rod_diameter_m"),
        stroke_m=_num(cp, "cylinder", "stroke_m"),
        v0_head_m3=_num(cp, "cylinder", "dead_volume_head_m3"),
        v0_rod_m3=_num(cp, "cylinder", "dead_volume_rod_m3"),
        leak_cyl=_num(cp, "cylinder", "internal_leakage_m3_per_s_per_pa"),
        leak_pump=_num(cp, "pump", "leakage_m3_per_s_per_pa"),
        mass_kg=_num(cp, "mechanics", "mass_kg"),
        viscous=_num(cp, "mechanics", "viscous_friction_n_per_m_per_s"),
        beta_pa=_num(cp, "fluid", "bulk_modulus_pa"),
        disp_m3_per_rev=_num(cp, "pump", "displacement_cc_per_rev") * 1e-6,
        tau_m_s=_num(cp, "motor", "time_constant_s"),
    )


def plant_from_ini(path: str | Path, delay_s: float = 1e-3, overrides: dict[str, str] | None = None) -> PlantLin:
    return read_plant_physics(path, overrides).linearise(delay_s)


# ---------------------------------------------------------------------- controllers
@dataclass(frozen=True)
class CtrlLin:
    """PID (k_max = 0) or SMCPID/ASPID inside the boundary layer (units mm, rpm, s)."""

    kp: float
    ki: float
    kd: float
    tau_d: float
    c1: float = 0.0
    c0: float = 0.0
    k_max: float = 0.0
    beta: float = 1.0

    @property
    def ksw(self) -> float:
        return self.k_max / self.beta if self.beta > 0 else 0.0

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w, dtype=float)
        der = s / (self.tau_d * s + 1.0)
        c = self.kp + self.ki / s + self.kd * der
        if self.ksw != 0.0:
            c = c + self.ksw * (der + self.c1 + self.c0 / s)
        return c

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """num, den of C(s) = [(P s + I)(tau s + 1) + D s^2] / (s (tau s + 1)),
        with P = kp + ksw c1, I = ki + ksw c0, D = kd + ksw."""
        k = self.ksw
        p, i, d = self.kp + k * self.c1, self.ki + k * self.c0, self.kd + k
        num = np.polyadd(np.polymul([p, i], [self.tau_d, 1.0]), [d, 0.0, 0.0])
        den = np.polymul([1.0, 0.0], [self.tau_d, 1.0])
        return num, den

    def scaled(self, which: str, factor: float) -> "CtrlLin":
        """kp, ki or kd (alone) times factor; "all": the whole C(s) times factor."""
        if which == "all":
            return replace(self, kp=self.kp * factor, ki=self.ki * factor, kd=self.kd * factor,
                           k_max=self.k_max * factor)
        if which not in ("kp", "ki", "kd"):
            raise ValueError(which)
        return replace(self, **{which: getattr(self, which) * factor})


def ctrl_from_params(p: dict[str, float], with_smc: bool) -> CtrlLin:
    """From a flat 'section.key' dict of a ctl_*.ini file (SIL units)."""
    c = CtrlLin(kp=p["pid.kp"], ki=p["pid.ki"], kd=p["pid.kd"], tau_d=p["loop.d_tau_s"])
    if with_smc:
        c = replace(c, c1=p["smc.c1"], c0=p["smc.c0"], k_max=p["smc.k_max_rpm"], beta=p["smc.beta"])
    return c


def loop_freqresp(plant: PlantLin, ctrl: CtrlLin, w: np.ndarray) -> np.ndarray:
    return plant.freqresp(w) * ctrl.freqresp(w)


# --------------------------------------------------------------------- gain margin
def phase_crossovers(w: np.ndarray, L: np.ndarray) -> list[tuple[float, float]]:
    """[(w_pc, |L(j w_pc)|)] at every crossing of -180 deg + k 360 deg by the unwrapped
    phase, interpolated linearly in log w (phase and log |L|)."""
    w = np.asarray(w, dtype=float)
    ph = np.unwrap(np.angle(L))
    # branch index: which (-180 + 360 k, 180 + 360 k] interval the phase is in
    z = (ph + np.pi) / (2.0 * np.pi)
    br = np.floor(z)
    idx = np.nonzero(np.diff(br) != 0)[0]
    out = []
    lw = np.log(w)
    lm = np.log(np.abs(L))
    for i in idx:
        # the crossing level between samples i and i+1
        level = max(br[i], br[i + 1])
        z0, z1 = z[i], z[i + 1]
        t = 0.0 if z1 == z0 else (level - z0) / (z1 - z0)
        t = min(max(t, 0.0), 1.0)
        wc = math.exp(lw[i] + t * (lw[i + 1] - lw[i]))
        mag = math.exp(lm[i] + t * (lm[i + 1] - lm[i]))
        out.append((wc, mag))
    return out


def gain_margin_db(L_or_fun, w: np.ndarray | None = None) -> float:
    """Gain margin [dB] of the loop L (an array on the grid ``w``, or a function of w).

    The smallest -20 log10 |L| over all phase crossovers; +inf if there is none.
    """
    if w is None:
        w = default_grid()
    L = L_or_fun(w) if callable(L_or_fun) else np.asarray(L_or_fun)
    pcs = phase_crossovers(w, L)
    if not pcs:
        return math.inf
    return min(-20.0 * math.log10(m) for _, m in pcs)


@functools.lru_cache(maxsize=32)
def pade_delay(T: float, order: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """num, den (highest power of s first) of the [order/order] Pade approximant of e^(-sT).

    Computed for e^(-x) and then scaled (x = sT): the Taylor coefficients of e^(-sT)
    itself span too many decades for the Pade solver.
    """
    from math import factorial

    from scipy.interpolate import pade

    if T <= 0.0:
        return np.array([1.0]), np.array([1.0])
    taylor = [(-1.0) ** k / factorial(k) for k in range(2 * order + 1)]
    p, q = pade(taylor, order)
    # p.coeffs: highest power of x first; coefficient of x^k times T^k
    pc, qc = np.asarray(p.coeffs, dtype=float), np.asarray(q.coeffs, dtype=float)
    pk = np.array([T ** (len(pc) - 1 - i) for i in range(len(pc))])
    qk = np.array([T ** (len(qc) - 1 - i) for i in range(len(qc))])
    num, den = pc * pk, qc * qk
    return num / den[-1], den / den[-1]


def closed_loop_poles(plant: PlantLin, ctrl: CtrlLin, pade_order: int = 4) -> np.ndarray:
    """Poles of 1/(1 + L) with the delay replaced by its Pade approximant."""
    npl, dpl = plant.rational()
    nc, dc = ctrl.rational()
    nd, dd = pade_delay(plant.delay_s, pade_order)
    # np.convolve is np.polymul without its poly1d objects (a leading zero of a factor only adds
    # leading zeros, trimmed here): the same coefficients at a fraction of the cost, which counts
    # in the bisection of the adaptation bounds (docs/notes/tuning_cost.md)
    num = np.trim_zeros(np.convolve(np.convolve(npl, nc), nd), "f")
    den = np.trim_zeros(np.convolve(np.convolve(dpl, dc), dd), "f")
    # cancel common factors s (a controller without ki has a zero at s = 0)
    while len(num) > 1 and len(den) > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    return np.roots(np.polyadd(den, num))


def is_stable(plant: PlantLin, ctrl: CtrlLin) -> bool:
    return bool(np.all(closed_loop_poles(plant, ctrl).real < 0.0))


def loop_gain_margin_db(plant: PlantLin, ctrl: CtrlLin, w: np.ndarray | None = None) -> float:
    """Gain margin of the loop, -inf if the closed loop is unstable."""
    if w is None:
        w = default_grid()
    if not is_stable(plant, ctrl):
        return -math.inf
    return gain_margin_db(loop_freqresp(plant, ctrl, w), w)


def bisect_factor(
    gm_of: Callable[[float], float],
    target_db: float = GM_TARGET_DB,
    a_max: float = 1e3,
    grid_step: float = 1.25,
    rel_tol: float = 1e-4,
) -> float:
    """The factor a >= 1 where gm_of(a) first falls to target_db.

    gm_of(1) must be above target_db.  Scans a = grid_step^k until gm_of(a) <=
    target_db, then bisects (in log a) between the last factor above and the first
    one at or below the target.  Returns a_max if the margin never falls so far.
    """
    lo = 1.0
    if not gm_of(lo) > target_db:
        return 1.0
    hi = lo
    while True:
        hi = min(lo * grid_step, a_max)
        if not gm_of(hi) > target_db:
            break
        if hi >= a_max:
            return a_max
        lo = hi
    while hi / lo - 1.0 > rel_tol:
        mid = math.sqrt(lo * hi)
        if gm_of(mid) > target_db:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class GainBounds:
    gm0_db: float
    kp: tuple[float, float]
    ki: tuple[float, float]
    kd: tuple[float, float]
    factors: tuple[float, float, float]  # the upper factors a* of kp, ki, kd

    def as_sets(self) -> dict[str, float]:
        """The [adapt] keys of ctl_assg.ini."""
        return {
            "adapt.kp_min": self.kp[0],
            "adapt.kp_max": self.kp[1],
            "adapt.ki_min": self.ki[0],
            "adapt.ki_max": self.ki[1],
            "adapt.kd_min": self.kd[0],
            "adapt.kd_max": self.kd[1],
        }


#: ctl_params.h ranges of the gains (the bounds may not leave them)
GAIN_RANGE = {"kp": 10000.0, "ki": 10000.0, "kd": 1000.0}


def adaptation_bounds(
    plant: PlantLin,
    ctrl: CtrlLin,
    target_db: float = GM_TARGET_DB,
    w: np.ndarray | None = None,
    a_max: float = 10.0,
    digits: int = 6,
) -> GainBounds:
    """The 3 dB rule: [k0/2, k0 a*] for kp, ki, kd, each scaled alone (see the module doc).

    The upper bound is rounded down and the lower bound up to ``digits`` significant
    digits so that the written bounds stay inside the exact ones and contain k0.
    """
    if w is None:
        w = default_grid()
    g = plant.freqresp(w)  # computed once; C(s) is linear in each gain
    c0 = ctrl.freqresp(w)
    s = 1j * w
    basis = {"kp": np.ones_like(s), "ki": 1.0 / s, "kd": s / (ctrl.tau_d * s + 1.0)}

    def gm_scaled(name: str, f: float) -> float:
        if not is_stable(plant, ctrl.scaled(name, f)):
            return -math.inf
        k0 = getattr(ctrl, name)
        return gain_margin_db(g * (c0 + (f - 1.0) * k0 * basis[name]), w)

    gm0 = -math.inf if not is_stable(plant, ctrl) else gain_margin_db(g * c0, w)
    bounds = {}
    factors = []
    for name in ("kp", "ki", "kd"):
        k0 = getattr(ctrl, name)
        if k0 <= 0.0 or not gm0 > target_db:
            a = 1.0
        else:
            a = bisect_factor(lambda f: gm_scaled(name, f), target_db, a_max)
        hi = min(k0 * a, GAIN_RANGE[name])
        lo = k0 / 2.0
        hi = max(_round_sig(hi, digits, "down"), k0)
        lo = min(_round_sig(lo, digits, "up"), k0)
        bounds[name] = (lo, hi)
        factors.append(a)
    return GainBounds(gm0, bounds["kp"], bounds["ki"], bounds["kd"], tuple(factors))


def _round_sig(x: float, digits: int, mode: str) -> float:
    if x == 0.0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(abs(x))) - (digits - 1)
    q = x / 10.0**e
    q = math.floor(q + 1e-9) if mode == "down" else math.ceil(q - 1e-9)
    return float(f"{q * 10.0**e:.{digits}g}")
