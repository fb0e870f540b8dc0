"""Independent double-precision model of one ASSG controller step.

Written from the paper (../shared/reference/000_ca488b401f14fbc0.txt, eqs. 6-41,
Tables 1-2), docs/controller.md, docs/gm11.md, docs/fuzzy.md and the public
headers lib/assg/include/assg/*.h (configuration fields and documented
semantics) -- not from lib/assg/src/*.c.  Where those texts are silent the
decision taken is written next to the line as "DECISION:"; the list with the
reasons is in docs/notes/assg_model.md.

Everything is plain Python floats (IEEE double).  GM(1,1) uses the textbook
least squares of eqs. 27-29 (centred normal equations, which in double are
exact to ~1e-13 for the windows of a 1 kHz loop) and the closed form of
eqs. 30-31; the fuzzy systems evaluate every rule of the table (no
partition-of-unity shortcut), with memberships computed by division.

Usage:
    m = AssgModel(cfg)          # cfg: dict as printed by assg_trace's "#cfg" line
    out = m.step(r, y)          # dict with the same names as the driver's CSV
"""

from __future__ import annotations

import math

import numpy as np

# ---------------------------------------------------------------------------
# Fuzzy rule tables, transcribed from the paper (Tables 1 and 2) as printed in
# docs/fuzzy.md.  Rows are input 1, columns input 2.  Table 1's "LB"/"LP"
# labels are the seventh term BP (docs/controller.md).
# ---------------------------------------------------------------------------
# The ramp-in length R of the prediction and the compensation (docs/controller.md, "Ramp-in").
RAMP = 16

APS_OUT = ["ES", "S", "M", "L", "EL"]
APS_TABLE = """
EL EL L  M  ES ES ES
EL L  M  S  ES ES ES
EL L  M  S  S  S  M
EL L  M  M  L  L  EL
M  S  S  S  L  EL EL
ES ES S  S  L  EL EL
ES ES ES S  EL EL EL
"""
AEF_OUT = ["ES", "S", "M", "L"]
AEF_TABLE = """
ES S  ES
M  L  M
ES S  ES
"""


def _parse_table(text: str, terms: list[str]) -> list[list[int]]:
    rows = [line.split() for line in text.strip().splitlines()]
    return [[terms.index(t) for t in row] for row in rows]


APS_RULES = _parse_table(APS_TABLE, APS_OUT)
AEF_RULES = _parse_table(AEF_TABLE, AEF_OUT)


def memberships(x: float, n: int) -> list[float]:
    """Uniform triangular partition of [-1, 1] with n terms, shoulder ends (docs/fuzzy.md)."""
    x = min(1.0, max(-1.0, x))
    step = 2.0 / (n - 1)
    mu = []
    for i in range(n):
        p = -1.0 + i * step
        if i == 0 and x <= p:
            mu.append(1.0)
        elif i == n - 1 and x >= p:
            mu.append(1.0)
        else:
            mu.append(max(0.0, 1.0 - abs(x - p) / step))
    return mu


def fuzzy_eval(rules: list[list[int]], centres: list[float], x1: float, x2: float) -> float:
    """Mamdani min-max inference, height defuzzification, over the whole table."""
    mu1 = memberships(x1, len(rules))
    mu2 = memberships(x2, len(rules[0]))
    h = [0.0] * len(centres)
    for i, m1 in enumerate(mu1):
        for j, m2 in enumerate(mu2):
            w = min(m1, m2)                       # AND = min
            t = rules[i][j]
            h[t] = max(h[t], w)                   # OR (aggregation) = max
    return sum(hj * cj for hj, cj in zip(h, centres)) / sum(h)


# ---------------------------------------------------------------------------
# GM(1,1) on a rolling window, eqs. 24-31 (GM1) and 33-40 (GM2)
# ---------------------------------------------------------------------------
class GM11:
    """Rolling-window GM(1,1) with the shift-to-level positivity option.

    x'(k) = x(k) - min(window) + L (docs/controller.md, gm11.h), so the model
    is invariant under a translation of the data; the prediction is shifted
    back.
    """

    def __init__(self, n: int, level: float, rd=None):
        self.rd = rd if rd is not None else (lambda x, unit="real": x)
        self.n = n
        self.level = level
        self.buf: list[float] = []
        self.fit_ok = False
        self.a = 0.0
        self.b = 0.0
        self.x1 = 0.0      # x'(1) of the fitted window
        self.m0 = 0.0      # window minimum of the fitted window

    def push(self, x: float) -> None:
        self.buf.append(x)                       # eq. 24: the last n samples
        if len(self.buf) > self.n:
            self.buf.pop(0)

    def full(self) -> bool:
        return len(self.buf) == self.n

    def fit(self) -> bool:
        if not self.full():
            return False                         # NOT_READY: the previous model is kept
        m0 = min(self.buf)
        xs = [x - m0 + self.level for x in self.buf]     # positivity shift
        x1 = []
        acc = 0.0
        for v in xs:                             # eq. 25: AGO
            acc += v
            x1.append(acc)
        z = [0.5 * (x1[k] + x1[k - 1]) for k in range(1, self.n)]   # eq. 26
        y = xs[1:]                               # eq. 27: x0(k) + a z(k) = b, k = 2..n
        nr = len(z)
        zm = sum(z) / nr
        ym = sum(y) / nr
        sxx = sum((zi - zm) ** 2 for zi in z)
        sxy = sum((zi - zm) * (yi - ym) for zi, yi in zip(z, y))
        if sxx <= 0.0:
            self.fit_ok = False
            return False
        # eqs. 28-29: [a b]^T = (D^T D)^-1 D^T E with D = [-z 1]; in centred form
        self.a = self.rd(-sxy / sxx, "coef")
        self.b = ym + self.a * zm
        self.x1 = xs[0]
        self.m0 = m0
        self.fit_ok = True
        return True

    def predict(self, delta: float) -> float:
        """x^(0)(n + delta) in the original units (eqs. 30-31)."""
        a, b = self.a, self.b
        m = self.n + delta - 1.0                 # eq. 30 counts k from 1 at the oldest sample
        # eq. 30/31: x1^(k) = (x'(1) - b/a) e^(-a(k-1)) + b/a and x0^(k) = x1^(k) - x1^(k-1), so
        # x0^(n+delta) = (b - a x'(1)) * (e^a - 1)/a * e^(-a m); the same expression, written without b/a.
        phi = math.expm1(a) / a if a != 0.0 else 1.0
        p = (b - a * self.x1) * phi * math.exp(-a * m)
        return self.rd(p + self.m0 - self.level)


# ---------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------
class AssgModel:
    """ASPID (eqs. 6-23) driven by the smart grey predictor (eqs. 24-41)."""

    def __init__(self, cfg: dict):
        self.c = dict(cfg)
        c = self.c
        self.dt = c["dt_us"] * 1e-6
        self.ramp = RAMP
        # loop: derivative filter gain dt/(d_tau + dt) (types.h)
        self.d_alpha = self.dt / (c["d_tau"] + self.dt)
        self.sgp_alpha = self.dt / (c["de_tau"] + self.dt)
        # APS output centres ES..EL evenly on [delta_min, delta_max] (sgp.h)
        self.delta_c = [c["delta_min"] + j * (c["delta_max"] - c["delta_min"]) / 4.0 for j in range(5)]
        self.gamma_c = list(c["gamma_c"])
        self.k0 = [c["kp"], c["ki"], c["kd"]]
        self.kmin = [c["kp_min"], c["ki_min"], c["kd_min"]]
        self.kmax = [c["kp_max"], c["ki_max"], c["kd_max"]]
        self.eta = [c["eta_p"], c["eta_i"], c["eta_d"]]
        # The fixed build holds every signal in Q16.16 and saturates at its range (scalar.h: "every
        # operation saturates"); the model applies that range where a tuned loop reaches it: S.
        # 1/beta and the fuzzy input scales are held as reciprocals (smcpid.h inv_beta, sgp.h inv_*)
        self.inv = {k: 1.0 / c[k] for k in ("beta", "e_scale", "de_scale", "r_scale", "dr_scale")}
        self.fixed = c.get("build") == "fixed"
        # rounding probe (None: pure double): "float" rounds every stage's result to binary32,
        # "fixed" to its Q format (real Q16.16, coef Q4.27, acc Q32.32).  The test measures how
        # far one rounding per stage moves each signal in the run at hand: the conditioning.
        self.rounding = None
        self.reset()

    def rd(self, x: float, unit: str = "real") -> float:
        if self.rounding is None:
            return x
        if self.rounding == "float":
            return float(np.float32(x))
        frac = {"real": 16, "coef": 27, "acc": 32}[unit]
        return round(x * 2.0 ** frac) / 2.0 ** frac

    def set_rounding(self, mode: str | None) -> None:
        """Switch the rounding probe on ("float", "fixed") or off (None); resets the state."""
        self.rounding = mode
        c = self.c
        self.d_alpha = self.rd(self.dt / (c["d_tau"] + self.dt))
        self.sgp_alpha = self.rd(self.dt / (c["de_tau"] + self.dt))
        self.delta_c = [self.rd(v) for v in self.delta_c]
        self.inv = {k: self.rd(1.0 / c[k]) for k in self.inv}
        self.reset()

    def _real(self, x: float) -> float:
        """The range of assg_real_t: [-32768, 32768 - 2^-16] in the fixed build, unbounded otherwise."""
        if self.fixed:
            return min(32768.0 - 2.0 ** -16, max(-32768.0, x))
        return x

    def reset(self) -> None:
        c = self.c
        # loop state
        self.k = list(self.k0)
        self.ie = 0.0
        self.de = 0.0
        self.prev_dsig = 0.0
        self.primed = False
        self.sat_dir = 0
        # SGP state
        self.gm1 = GM11(c["gm1_n"], c["gm1_level"], self.rd)
        self.gm2 = GM11(c["gm2_n"], c["gm2_level"], self.rd)
        self.delta = c["delta_init"]
        self.sgp_primed = False
        self.prev_e = 0.0
        self.sde = 0.0
        self.prev_r = 0.0
        self.prev_resid = 0.0
        self.y_hat1 = None
        self.ramp1 = 0
        self.ramp2 = 0

    # ---- smart grey predictor --------------------------------------------
    def sgp(self, r: float, y: float) -> dict:
        c = self.c
        out = {}
        # 1. residual of GM1's one-step prediction made at k-1 (eq. 34) into GM2's window (eq. 33)
        # DECISION: before the first one-step prediction exists there is no residual: 0, and
        # nothing enters GM2's window.
        if self.y_hat1 is not None:
            resid = self.rd(y - self.y_hat1)
            self.gm2.push(resid)
        else:
            resid = 0.0
        # 2. y(k) into GM1's window (eq. 24)
        self.gm1.push(y)
        # 3. fuzzy step size (Table 1, Table 2, eq. 32)
        e = r - y
        if not self.sgp_primed:
            # DECISION: the first sample has no derivative (de = 0, no residual change), like the loop
            self.sde = 0.0
            dres = 0.0
            self.prev_r = r
        else:
            self.sde = self.rd(self.sde + self.sgp_alpha * ((e - self.prev_e) / self.dt - self.sde))
            dres = (resid - self.prev_resid) / self.dt
        delta_as = self.rd(fuzzy_eval(APS_RULES, self.delta_c, self.rd(e * self.inv["e_scale"]),
                                      self.rd(self.sde * self.inv["de_scale"])))
        gamma_aef = self.rd(fuzzy_eval(AEF_RULES, self.gamma_c, self.rd(resid * self.inv["r_scale"]),
                                       self.rd(dres * self.inv["dr_scale"])))
        gamma_l = self.gamma_c[3]
        # ramp-in (docs/controller.md): gamma = gamma_L + w1 (gamma_AEF - gamma_L).
        # DECISION: w1 counts the good GM1 predictions made before this sample (this sample's is
        # made with the delta computed here); y_hat below uses the count including this sample's.
        w1_prev = min(self.ramp1, self.ramp) / self.ramp
        gamma = gamma_l + w1_prev * (gamma_aef - gamma_l)
        delta = gamma * self.delta + (1.0 - gamma) * delta_as           # eq. 32
        delta = self.rd(min(c["delta_max"], max(c["delta_min"], delta)))  # clamp after eq. 32
        self.delta = delta
        # 4. GM1 fit (eqs. 25-29) and predictions at k + delta and k + 1 (eqs. 30-31)
        y_hat = y
        gm1_ok = self.gm1.fit()
        if gm1_ok:
            yd = self.gm1.predict(delta)
            self.y_hat1 = self.gm1.predict(1.0)
            self.ramp1 = min(self.ramp1 + 1, self.ramp)
            w1 = self.ramp1 / self.ramp
            y_hat = self.rd(y + w1 * (yd - y))
        else:
            self.ramp1 = 0
            self.y_hat1 = None if not self.gm1.full() else y
        # 5. GM2 fit (eqs. 35-38), epshat(k+1) (eqs. 39-40), du (eq. 41)
        resid_hat = 0.0
        du = 0.0
        if self.gm2.fit():
            resid_hat = self.gm2.predict(1.0)
            self.ramp2 = min(self.ramp2 + 1, self.ramp)
            w2 = self.ramp2 / self.ramp
            du = w2 * c["k_sg"] * resid_hat                              # eq. 41, blended in
            du = self.rd(min(c["comp_limit"], max(-c["comp_limit"], du)))
        else:
            self.ramp2 = 0
        # not in the paper: the prediction's weight in y_hat (1: the paper, 0: off, y_hat = y)
        w = c.get("pred_weight", 1.0)
        if w == 0.0:
            y_hat = y
        elif w != 1.0:
            y_hat = self.rd(y + self.rd(w * self.rd(y_hat - y)))  # as the C: three rounded operations
        # 6. reference carried to the same horizon (docs/controller.md)
        r_hat = self.rd(r + c["preview"] * delta * (r - self.prev_r))
        self.prev_r = r
        self.prev_e = e
        self.prev_resid = resid
        self.sgp_primed = True
        out.update(delta=delta, delta_as=delta_as, gamma=gamma, y_hat=y_hat, r_hat=r_hat,
                   resid=resid, resid_hat=resid_hat, du=du, gm1_ok=gm1_ok)
        return out

    # ---- ASPID ------------------------------------------------------------
    def aspid(self, r: float, y: float, u_add: float) -> dict:
        c = self.c
        e = self.rd(r - y)                                              # eq. 6
        dsig = c["d_ref_weight"] * r - y
        if not self.primed:
            # DECISION (pid.h "bumpless first sample"): no derivative on the first sample
            self.de = 0.0
        else:
            self.de = self.rd(self.de + self.d_alpha * ((dsig - self.prev_dsig) / self.dt - self.de))
        self.prev_dsig = dsig
        self.primed = True
        de = self.de
        # integral of e: frozen while the previous output was clipped in the direction of e,
        # clamped to +-integ_limit (smcpid.h)
        # DECISION: rectangle rule including the present sample
        if not (self.sat_dir * e > 0):
            self.ie = self.rd(self.ie + e * self.dt, "acc")
            lim = c["integ_limit"]
            self.ie = min(lim, max(-lim, self.ie))
        ie = self.ie
        s = self.rd(self._real(de + c["c1"] * e + c["c0"] * ie))        # eq. 9
        kp, ki, kd = self.k
        u_pid = self.rd(kp * e + ki * ie + kd * de)                     # eq. 16
        x = s * self.inv["beta"]
        u_sw = c["k_max"] * min(1.0, max(-1.0, x))                      # eqs. 22-23
        u_raw = u_pid + u_sw + u_add                                    # eq. 15 (+ eq. 41)
        u = min(c["u_max"], max(c["u_min"], u_raw))
        sat_dir = 1 if u_raw > c["u_max"] else (-1 if u_raw < c["u_min"] else 0)
        self.sat_dir = sat_dir
        # eq. 21 with the guards of docs/controller.md: dead zone, leakage, no update while clipped,
        # projection.  The new gains act from the next sample.
        # DECISION: "clipped" is this step's output; leakage acts only when eq. 21 is applied
        # (docs/controller.md "at each update"; aspid.h says "every sample"), on the gain after
        # the gradient step, before the projection.
        adapted = abs(s) > c["s_dead"] and sat_dir == 0
        if adapted:
            grad = [e, ie, de]
            for j in range(3):
                kj = self.k[j] + self.eta[j] * s * grad[j]              # eq. 21
                kj -= c["leak"] * (kj - self.k0[j])                     # sigma modification
                self.k[j] = self.rd(min(self.kmax[j], max(self.kmin[j], kj)), "acc")  # projection
        return dict(u=u, e=e, de=de, ie=ie, s=s, u_pid=u_pid, u_sw=u_sw, u_add=u_add, u_raw=u_raw,
                    kp=kp, ki=ki, kd=kd, kp_next=self.k[0], ki_next=self.k[1], kd_next=self.k[2],
                    adapted=int(adapted), sat_dir=sat_dir)

    def step(self, r: float, y: float) -> dict:
        """One ASSG step (assg_ctrl.h): the SGP on (r, y), then the ASPID on (r_hat, y_hat) plus du."""
        g = self.sgp(r, y)
        a = self.aspid(g["r_hat"], g["y_hat"], g["du"])
        a.update(g)
        return a
