"""The automatic tuning procedure, the same for every controller (docs/sil.md, "Tuning").

    python -m assg_tools.tune --bin build/host/assg_sil [--budget N] [--controllers ...] --out params/

Objective: J = mean over 4 runs of the float build -- the tuning scenarios
(scenarios/tune_multisine.ini and scenarios/tune_trapezoid.ini, never used for
evaluation) on each of the plants of tune_plants() (the nominal plant file, and the
slowest corner of the sweep's uncertainty box: bulk modulus x BULK_MODULUS_FACTOR[0],
mass MASS_KG[1]) -- of the run's cost

    c = rmse_m + w_hf * u_hf_rms_rpm,   w_hf = Kv * tau_m  [m per rpm],

where u_hf_rms_rpm is the runner's RMS of the motor speed command above the motor's
bandwidth 1/(2 pi tau_m) (second-order Butterworth high-pass), Kv = D / A_H the piston
speed per rpm and tau_m the motor time constant, both from the plant file: the command
chatter is counted as the piston travel its amplitude stands for over one motor time
constant.  Plus PENALTY_FLAG_M per run that reports step_errors > 0 or saturations >
0; a run that fails costs FAIL_RMSE_M.  Two checks add to the cost of the nominal
runs (3 more runs): the fragility check (each nominal run again with half the plant
sub-step; a relative RMSE change d > FRAGILITY_MAX costs FRAGILITY_SLOPE * RMSE *
(d - FRAGILITY_MAX)) and the fixed-build check (the first scenario in the fixed-point
build: PENALTY_FLAG_M each for saturations, step errors, and an RMSE more than
FIXED_RMSE_TOL away from the float run's).  docs/sil.md says why.

Search space: every gain-like parameter of the controller (SPACES below; the coordinates,
start values and scales are those of params/schema.toml), in log10
space for strictly positive parameters (DECADES = 3 decades either side of the
hand-set start value, cut to the schema's ranges), linear for d_ref_weight and
preview in [0, 1] and for k_sg (either sign) in +-1/(Kv T), the dead-beat scale of the
plant file and the control period.  A parameter marked ``off`` also takes exactly 0
(the lowest OFF_FRACTION of its unit interval): the adaptation rates, SMCPID's switching
gain, FPID's fuzzy corrections, ASSG's compensation limit.  ASSG's prediction step
interval is searched as delta_min in [0.01, 8] and delta_max / delta_min.  So every
nested point (NESTS, nested_point) is in the search space.  Every other key keeps the
value of the initial file.  For ASSG the [adapt] gain bounds are computed for each
candidate from its nominal gains with the 3 dB gain-margin rule on the linear plants of
the tuning runs' conditions (condition_plants_lin: their delays, a drift's end state and
corners, a mismatch), the three gains scaled together (joint_bounds), unless the candidate
gives them (the nested SMCPID point: bounds = nominal gains).

Optimiser: a tuning run cannot lose a point it has seen.
 1. candidates: the initial file (the incumbent), the hand-set start, and the nested
    points of the simpler controllers it contains (ASSG > SMCPID > PID, FPID > PID),
    mapped into its parameters from their tuned best; all evaluated first (full J);
 2. IPOP-CMA-ES (the ``cmaes`` package, seeded; ipop_search) in the unit cube from the best
    candidate: runs to their convergence test, restarts with a doubled population, until two
    runs agree (AGREE_REL) or the budget B = BUDGET_PER_PARAM x (number of tuned parameters)
    is spent; then a bounded Nelder-Mead polish (POLISH_SHARE of B at least).  A search
    candidate runs the scenario x plant runs only, each with the runner's --abort-above at
    ABORT_FACTOR x the incumbent's cost of that run (AbortRule); the checks run only for a
    candidate that beats the incumbent (checks="improving"), so the incumbent has its full J;
 3. the finalists (the candidates and the FINALISTS best distinct points of the search) get
    the full J and the acceptance gate (Gate); the best finalist that passes is written, so
    J(result) <= J(incumbent) and J(result) <= J(nested point) whenever those pass.  The
    evaluations, aborts, runner runs and control steps are recorded.
Every step is deterministic (seeded CMA-ES, deterministic runner), so a seed gives the
same result on any number of workers.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import dataclasses
import datetime as _dt
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from . import ini_text, linear, provenance, schema, silrun
from .silrun import CONTROLLERS, SilError, SilJob

TUNE_SCENARIOS = ("scenarios/tune_multisine.ini", "scenarios/tune_trapezoid.ini")
PENALTY_FLAG_M = 1.0   # per run with step_errors > 0 or saturations > 0
FAIL_RMSE_M = 10.0     # a run that fails (non-zero exit)
DEFAULT_PLANT = "params/eha_default.ini"
#: The plant uncertainty of the project: the randomised sweep (sweep.py) draws the bulk
#: modulus as the plant file's value times U(BULK_MODULUS_FACTOR) and the moving mass
#: from U(MASS_KG).
BULK_MODULUS_FACTOR = (0.7, 1.3)
MASS_KG = (10.0, 50.0)
#: fragility check: a nominal-plant run whose RMSE moves by more than FRAGILITY_MAX
#: (relative) when the sub-step is halved costs FRAGILITY_SLOPE * RMSE * the excess more
FRAGILITY_MAX = 1e-3
FRAGILITY_SLOPE = 1000.0
#: fixed-build check: the fixed-point build's RMSE must stay within this of the float build's
#: (a quarter of the 2 % the evaluation asks for: a parameter such as a large smc.beta, whose
#: reciprocal Q16.16 holds to a few LSB only, shifts a gain systematically)
FIXED_RMSE_TOL = 0.005
DEFAULT_SEED = 1
SIG_DIGITS = 6         # candidates are rounded to this many significant digits before they run


@dataclass(frozen=True)
class Dim:
    """One tuned parameter: INI key, bounds, hand-set start, scale.  With ``off`` the
    lowest OFF_FRACTION of the unit interval maps to exactly 0 (the parameter switched
    off: adaptation rate 0, switching gain 0, ...) and the rest to [lo, hi]."""

    key: str
    lo: float
    hi: float
    x0: float
    log: bool = True
    why: str = ""
    off: bool = False

    def _span(self) -> tuple[float, float]:
        return (OFF_FRACTION, 1.0) if self.off else (0.0, 1.0)

    def to_unit(self, x: float) -> float:
        a, b = self._span()
        if self.off and x <= 0.0:
            return 0.0
        x = min(max(float(x), self.lo), self.hi)
        if self.log:
            w = (math.log10(x) - math.log10(self.lo)) / (math.log10(self.hi) - math.log10(self.lo))
        else:
            w = (x - self.lo) / (self.hi - self.lo)
        return a + (b - a) * w

    def from_unit(self, u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        a, b = self._span()
        if self.off and u < OFF_FRACTION:
            return 0.0
        u = (u - a) / (b - a)
        if self.log:
            x = 10.0 ** (math.log10(self.lo) + u * (math.log10(self.hi) - math.log10(self.lo)))
        else:
            x = self.lo + u * (self.hi - self.lo)
        return round_sig(min(max(x, self.lo), self.hi), SIG_DIGITS)


#: share of the unit interval of an ``off`` dimension that means "exactly 0"
OFF_FRACTION = 0.05


def round_sig(x: float, digits: int = SIG_DIGITS) -> float:
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits}g}")


#: half-width of the log10 search interval around the hand-set value [decades]
DECADES = 3.0


def decade(key: str, x0: float, lo_limit: float | None = None, hi_limit: float | None = None, why: str = "",
           off: bool = False) -> Dim:
    """log10 space, DECADES either side of x0, cut to the schema's range (with ``off``:
    and exactly 0 at the low end)."""
    lo, hi = x0 / 10.0**DECADES, x0 * 10.0**DECADES
    if lo_limit is not None:
        lo = max(lo, lo_limit)
    if hi_limit is not None:
        hi = min(hi, hi_limit)
    return Dim(key, lo, hi, x0, True, why, off)


def ksg_scale_rpm_per_mm(phys: linear.PlantPhysics, dt_s: float = 1e-3) -> float:
    """The dead-beat scale of the eq. 41 compensation gain: a position error of 1 mm is
    removed in one control period T by 1 / (Kv T) rpm (Kv = D / A_H in mm/s per rpm):
    295 rpm/mm with the default plant file and T = 1 ms."""
    return 1.0 / (phys.kv_mm_s_per_rpm() * dt_s)


#: the k_sg interval is +-KSG_SPAN_FACTOR times the dead-beat scale
KSG_SPAN_FACTOR = 1.0

#: a derived search coordinate: delta_max = delta_min * ratio (tune.derive_sets)
DELTA_RATIO = "sgp.delta_max_over_min"
DELTA_INIT = 2.0


def _dim(spec: schema.Param | Mapping, key: str, ksg_scale: float) -> Dim:
    """The search coordinate ``key`` with its treatment in params/schema.toml: ``start``
    (the hand-set start value of the initial parameter files, kept in the schema so that
    the search space does not move when the tuner overwrites those files), ``tune`` (log |
    linear), ``search`` (an explicit interval; "ksg": +-KSG_SPAN_FACTOR x the dead-beat
    scale of the plant), ``search_lo``, ``off`` and ``why``; a log coordinate without an
    interval spans DECADES either side of the start."""
    get = spec.get if isinstance(spec, Mapping) else spec.__dict__.get
    x0, log, why, off, search = get("start"), get("tune") == "log", get("why") or "", bool(get("off")), get("search")
    if search == "ksg":
        k = round_sig(KSG_SPAN_FACTOR * ksg_scale, 3)
        return Dim(key, -k, k, x0, False,
                   why=f"eq. 41 compensation gain, either sign, +-{KSG_SPAN_FACTOR:g} x the dead-beat scale 1/(Kv T)")
    if search is not None:
        return Dim(key, float(search[0]), float(search[1]), x0, log, why, off)
    if not log:
        raise ValueError(f"{key}: a linear coordinate needs its search interval in {schema.SCHEMA}")
    return decade(key, x0, lo_limit=get("search_lo"), why=why, off=off)


def _spaces_uncut(ksg_scale: float) -> dict[str, tuple[Dim, ...]]:
    """Each controller's tuned coordinates (params/schema.toml: [controller.*] tuned), in order.
    ASSG tunes its SMCPID part exactly like SMCPID, and every coordinate can express the
    nested points (the ``off`` ones take exactly 0)."""
    sch = schema.load()
    return {c: tuple(_dim(sch.params.get(k) or sch.coordinates[k], k, ksg_scale) for k in spec["tuned"])
            for c, spec in sch.controllers.items()}


def ctl_param_ranges(root: Path | None = None) -> dict[str, tuple[float, float]]:
    """The [lo, hi] range of every controller parameter, from params/schema.toml (the
    runner's reader rejects values outside them: its table is generated from the schema)."""
    return schema.load(root).ranges()


def cut_to_ranges(space: Sequence[Dim], ranges: Mapping[str, tuple[float, float]]) -> tuple[Dim, ...]:
    """Each interval cut to the parameter's range in params/schema.toml (log10 intervals
    also stay above 0)."""
    out = []
    for d in space:
        if d.key not in ranges:  # a derived coordinate (DELTA_RATIO)
            out.append(d)
            continue
        lo, hi = ranges[d.key]
        nlo, nhi = max(d.lo, lo), min(d.hi, hi)
        if d.log and nlo <= 0.0:
            nlo = d.lo
        if not nlo < nhi or not nlo <= d.x0 <= nhi:
            raise ValueError(f"{d.key}: search interval [{nlo}, {nhi}] is empty or misses the start {d.x0}")
        out.append(Dim(d.key, nlo, nhi, d.x0, d.log, d.why, d.off))
    return tuple(out)


_RANGES = ctl_param_ranges()


#: ADRC's b0 is searched B0_DECADES either side of the plant file's Kv / tau_m (a model gain,
#: known to within a factor; Gao 2003)
B0_DECADES = 1.0


def plant_starts(phys: linear.PlantPhysics) -> dict[str, dict[str, float]]:
    """The coordinates whose start and interval come from the plant file y/u = Kv / (s (tau_m s + 1))
    (Kv = D / A_H in mm/s per rpm, tau_m the motor's time constant): the feedforward's ideal
    gains k_v = 1/Kv, k_a = tau_m/Kv, searched over [0, 2 x] (0 = off: the nested point), and
    ADRC's b0 = Kv/tau_m, searched B0_DECADES either side.  Starts at 4 significant digits, the
    interval ends of the feedforward at 1: with params/eha_default.ini these are the schema's
    start and search values (test_param_schema checks the space against the schema)."""
    kv, tau = phys.kv_mm_s_per_rpm(), phys.tau_m_s
    b0 = kv / tau
    return {
        "ff.k_v_rpm_per_mm_s": {"x0": round_sig(1.0 / kv, 4), "lo": 0.0, "hi": round_sig(2.0 / kv, 1)},
        "ff.k_a_rpm_per_mm_s2": {"x0": round_sig(tau / kv, 4), "lo": 0.0, "hi": round_sig(2.0 * tau / kv, 1)},
        "adrc.b0_mm_s2_per_rpm": {"x0": round_sig(b0, 4), "lo": round_sig(b0 / 10.0**B0_DECADES, 4),
                                  "hi": round_sig(b0 * 10.0**B0_DECADES, 4)},
    }


def spaces_for(plant_file: Path | None = None, dt_s: float = 1e-3) -> dict[str, tuple[Dim, ...]]:
    """The search spaces; the k_sg interval is scaled from the plant file (Kv) and the
    control period, the feedforward's and ADRC's b0 from its Kv and tau_m (plant_starts)."""
    phys = linear.read_plant_physics(plant_file or silrun.repo_root() / DEFAULT_PLANT)
    ps = plant_starts(phys)
    return {c: cut_to_ranges(tuple(dataclasses.replace(d, **ps[d.key]) if d.key in ps else d for d in v), _RANGES)
            for c, v in _spaces_uncut(ksg_scale_rpm_per_mm(phys, dt_s)).items()}


SPACES: dict[str, tuple[Dim, ...]] = spaces_for()


def derive_sets(controller: str, cand: Mapping[str, float]) -> dict[str, float]:
    """A candidate of the search space as runner keys: DELTA_RATIO becomes sgp.delta_max
    and sgp.delta_init (delta_min <= delta_init <= delta_max)."""
    out = dict(cand)
    if DELTA_RATIO in out:
        ratio = out.pop(DELTA_RATIO)
        dmin = out.get("sgp.delta_min", 1.0)
        dmax = round_sig(min(32.0, dmin * ratio))
        out["sgp.delta_max"] = dmax
        out["sgp.delta_init"] = round_sig(min(max(DELTA_INIT, dmin), dmax))
    return out


def scenario_sensor_delay_periods(scenario: str | Path) -> int:
    """The scenario's [sensor] delay_s in whole control periods, rounded as the runner does
    (host_sim/sil/scenario.c: floor(delay / T + 0.5))."""
    sc = ini_text.read_ini(scenario)
    dt_s = float(sc.get("scenario", {}).get("control_period_us", 1000)) * 1e-6
    delay = float(sc.get("sensor", {}).get("delay_s", 0.0))
    return int(math.floor(delay / dt_s + 0.5))


def run_sets(controller: str, scenario: str | Path, sets: Mapping[str, float]) -> dict[str, float]:
    """The --set options of one run: SMITHPID's loop delay is the condition's sensor delay
    (schema: smith.delay_periods is derived), unless the candidate gives it (the nested PID)."""
    out = dict(sets)
    if controller == "smithpid" and SMITH_DELAY not in out:
        out[SMITH_DELAY] = float(scenario_sensor_delay_periods(scenario))
    return out


def to_space(space: Sequence[Dim], values: Mapping[str, float]) -> np.ndarray:
    """A full parameter set (runner keys) as a point of the unit cube of ``space``."""
    u = []
    for d in space:
        if d.key == DELTA_RATIO:
            x = values.get("sgp.delta_max", d.x0) / max(values.get("sgp.delta_min", 1.0), 1e-9)
        else:
            x = values.get(d.key, d.x0)
        u.append(d.to_unit(x))
    return np.clip(np.array(u, dtype=float), 0.0, 1.0)


# ------------------------------------------------------------- nested controllers
#: which simpler controllers each controller contains (docs/sil_reference.md, "Tuning: the nested points and CMA-ES")
NESTS: dict[str, tuple[str, ...]] = {"pid": (), "fpid": ("pid",), "smcpid": ("pid",), "assg": ("smcpid", "pid"),
                                     "pid_ff": ("pid",), "assg_ff": ("assg", "pid_ff"), "adrc": (),
                                     "smithpid": ("pid",)}
#: the order in which a study tunes them: a controller after those it contains
TUNE_ORDER = ("pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid")
#: the feedforward's keys (pid_ff, assg_ff): k_v = k_a = 0 is the controller without it
FF_KEYS = ("ff.k_v_rpm_per_mm_s", "ff.k_a_rpm_per_mm_s2")
#: the controllers whose [adapt] kp/ki/kd bounds come from the gain-margin rule at the candidate's
#: nominal gains (Objective.sets_for): ASSG, and ASSG_FF (the feedforward is outside the loop, so the
#: loop and its gain margin are ASSG's)
ADAPTIVE = ("assg", "assg_ff")
#: the Smith predictor's loop delay, derived per run from the condition's scenario ([sensor] delay_s)
SMITH_DELAY = "smith.delay_periods"


def nested_point(small: str, big: str, p: Mapping[str, float]) -> dict[str, float]:
    """The parameters of controller ``big`` that make it behave as controller ``small``
    with the (full, runner-key) parameters ``p``:

    - PID in FPID: the same PID keys, dkp_max = dki_max = dkd_max = 0 (exact);
    - PID in SMCPID: the same gains and loop keys, k_max = 0, integ_limit = i_max / ki
      (the PID clamps ki*int(e) to +-i_max, SMCPID clamps int(e)), c1 = c0 = 1 (the
      surface is unused; small, so the fixed build does not saturate); within 1e-4 in RMSE;
    - SMCPID in ASSG: the SMCPID keys, eta = 0, adaptation bounds = the nominal gains,
      k_sg = 0, comp_limit = 0, preview = 0, pred_weight = 0 (the predictor off: the
      ASPID sees y), delta in [0.01, 0.02] (unused): the same law as SMCPID;
    - PID in ASSG: PID in SMCPID, then SMCPID in ASSG;
    - PID in PID_FF, ASSG in ASSG_FF: the same keys, k_v = k_a = 0 (exact);
    - PID_FF in ASSG_FF: PID in ASSG with PID_FF's feedforward (as PID in ASSG, within 1e-4);
    - PID in SMITHPID: the same PID keys, delay = 0 (exact: no predictor); this fixes the
      derived delay at 0 on every condition, where the searched points get the condition's."""
    loop = {k: v for k, v in p.items() if k.startswith("loop.")}
    gains = {k: p[k] for k in ("pid.kp", "pid.ki", "pid.kd")}
    if small == big:
        return dict(p)
    if small == "pid" and big == "fpid":
        out = dict(loop, **gains)
        out["pid.i_max_rpm"] = p["pid.i_max_rpm"]
        out.update({"fpid.dkp_max": 0.0, "fpid.dki_max": 0.0, "fpid.dkd_max": 0.0})
        return out
    if small == "pid" and big == "smcpid":
        out = dict(loop, **gains)
        lim = p["pid.i_max_rpm"] / p["pid.ki"] if p["pid.ki"] > 0 else 1e4
        out["smc.integ_limit_mm_times_s"] = round_sig(min(max(lim, 1e-3), 1e4))
        out["smc.k_max_rpm"] = 0.0
        # S (eq. 9) does nothing without the switching term, but in the fixed build a large
        # c0 * int(e) overflows Q16.16 and counts as saturations: keep the surface small
        out["smc.c1"] = 1.0
        out["smc.c0"] = 1.0
        return out
    if small == "smcpid" and big == "assg":
        out = {k: v for k, v in p.items() if k.split(".")[0] in ("loop", "pid", "smc")}
        out.update({"adapt.eta_p": 0.0, "adapt.eta_i": 0.0, "adapt.eta_d": 0.0,
                    "adapt.kp_min": p["pid.kp"], "adapt.kp_max": p["pid.kp"],
                    "adapt.ki_min": p["pid.ki"], "adapt.ki_max": p["pid.ki"],
                    "adapt.kd_min": p["pid.kd"], "adapt.kd_max": p["pid.kd"],
                    "sgp.k_sg": 0.0, "sgp.comp_limit_rpm": 0.0, "sgp.preview": 0.0, "sgp.pred_weight": 0.0,
                    "sgp.delta_min": 0.01, "sgp.delta_init": 0.02, "sgp.delta_max": 0.02})
        return out
    if small == "pid" and big == "assg":
        smc = nested_point("pid", "smcpid", p)
        # beta, the SMCPID key PID does not set, does nothing with k_max = 0: the ASSG file's
        return nested_point("smcpid", "assg", smc)
    if (small, big) in (("pid", "pid_ff"), ("assg", "assg_ff")):
        out = {k: v for k, v in p.items() if k.split(".")[0] != "ff"}
        out.update({k: 0.0 for k in FF_KEYS})
        return out
    if small == "pid_ff" and big == "assg_ff":
        out = nested_point("pid", "assg", {k: v for k, v in p.items() if k.split(".")[0] != "ff"})
        out.update({k: p[k] for k in FF_KEYS})
        return out
    if small == "pid" and big == "smithpid":
        out = dict(loop, **gains)
        out["pid.i_max_rpm"] = p["pid.i_max_rpm"]
        out[SMITH_DELAY] = 0.0
        return out
    raise ValueError(f"{small} is not nested in {big}")


# ------------------------------------------------------------------- INI helpers
def read_ini_flat(path: str | Path) -> dict[str, float]:
    """A ctl_*.ini file as {'section.key': value} (read by the runner's rules: ini_text.read_ini)."""
    return {f"{s}.{k}": float(v) for s, kv in ini_text.read_ini(path).items() for k, v in kv.items()}


_TUNER_MARK = "; tune:"
INI_LINE_MAX = 100  # header comment lines are wrapped to this width (readability; the reader takes 4095)


def _wrap_header(header: Sequence[str]) -> list[str]:
    import textwrap

    out = []
    for h in header:
        out.extend(textwrap.wrap(h, INI_LINE_MAX - len(_TUNER_MARK) - 1, break_on_hyphens=False, break_long_words=False) or [""])
    return [f"{_TUNER_MARK} {x}".rstrip() for x in out]


def write_ini(template_text: str, values: Mapping[str, float], header: Sequence[str]) -> str:
    """The template with the values of ``values`` replaced in place (comments and
    order kept), its old tuner header lines dropped and ``header`` put after the
    leading description comment."""
    lines = template_text.splitlines()
    out: list[str] = []
    section = None
    seen = set()
    lead = True
    for line in lines:
        s = line.strip()
        if s.startswith(_TUNER_MARK):
            continue
        if lead and not s.startswith((";", "#")):
            # end of the leading comment block
            out.extend(_wrap_header(header))
            lead = False
        if s.startswith("[") and s.endswith("]"):
            section = s[1:-1].strip()
        elif section is not None and "=" in s and not s.startswith((";", "#")):
            key = s.split("=", 1)[0].strip()
            full = f"{section}.{key}"
            if full in values:
                indent = line[: len(line) - len(line.lstrip())]
                line = f"{indent}{key} = {fmt_value(values[full])}"
                seen.add(full)
        out.append(line)
    if lead:
        out.extend(_wrap_header(header))
    missing = set(values) - seen
    if missing:
        raise ValueError(f"keys not in the template: {', '.join(sorted(missing))}")
    return "\n".join(out) + "\n"


def fmt_value(x: float) -> str:
    x = float(x)
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.{SIG_DIGITS}g}"


def clean_description(text: str) -> str:
    """Drop the "Written by `make tune`." sentence of a hand-written header line."""
    return re.sub(r"\s*Written by `make tune`\.?", "", text).rstrip()


# --------------------------------------------------------------------- objective
@dataclass(frozen=True)
class TunePlant:
    """One plant of the objective: a name and [plant] overrides of the plant file."""

    name: str
    overrides: Mapping[str, float]
    why: str = ""


def tune_plants(phys: linear.PlantPhysics) -> tuple[TunePlant, ...]:
    """The nominal plant and the slowest corner of the uncertainty box: soft oil and the
    heaviest mass give the lowest hydraulic frequency (87 Hz -> 32 Hz with the default
    file), the corner where a loop runs out of gain margin first."""
    beta = round_sig(phys.beta_pa * BULK_MODULUS_FACTOR[0])
    return (
        TunePlant("nominal", {}, "the plant file"),
        TunePlant(
            "slow",
            {"fluid.bulk_modulus_pa": beta, "mechanics.mass_kg": MASS_KG[1]},
            f"bulk modulus x {BULK_MODULUS_FACTOR[0]:g}, mass {MASS_KG[1]:g} kg: the lowest hydraulic frequency "
            "of the sweep's box",
        ),
    )


def chatter_weight_m_per_rpm(phys: linear.PlantPhysics) -> float:
    """w_hf = Kv * tau_m [m per rpm]: the piston travel that one rpm of command stands for
    over one motor time constant (3.4e-5 m/rpm with the default file)."""
    return phys.kv_mm_s_per_rpm() * 1e-3 * phys.tau_m_s


_DERIVED_DIR: list[Path] = []


def _derived_dir() -> Path:
    """One temporary directory per process for the scenario files with [plant] overrides."""
    if not _DERIVED_DIR:
        d = Path(tempfile.mkdtemp(prefix="assg-tune-"))
        atexit.register(shutil.rmtree, d, True)
        _DERIVED_DIR.append(d)
    return _DERIVED_DIR[0]


def _plant_keys(text: str) -> set[str]:
    """The keys of the [plant] sections of a scenario file."""
    keys, sec = set(), None
    for line in text.splitlines():
        t = line.strip()
        if t.startswith("[") and t.endswith("]"):
            sec = t[1:-1].strip()
        elif sec == "plant" and "=" in t and not t.startswith((";", "#")):
            keys.add(t.split("=", 1)[0].strip())
    return keys


def scenario_on_plant(scenario: Path, plant: TunePlant, derived_dir: Path | None = None) -> Path:
    """The scenario file itself for the nominal plant, else a copy with the plant's overrides
    in its [plant] section (a key the scenario's own [plant] section sets may not be overridden)."""
    if not plant.overrides:
        return scenario
    text = scenario.read_text(encoding="utf-8")
    both = _plant_keys(text) & set(plant.overrides)
    if both:
        raise ValueError(f"{scenario}: its [plant] section sets {', '.join(sorted(both))}, which the tuning plant "
                         f"'{plant.name}' overrides")
    d = derived_dir if derived_dir is not None else _derived_dir()
    d.mkdir(parents=True, exist_ok=True)
    out = d / f"{scenario.parent.name}_{scenario.stem}@{plant.name}.ini"
    # into the scenario's own [plant] section if it has one (a section may be given once)
    body = ini_text.set_keys(text, {"plant": {k: silrun.format_value(v) for k, v in plant.overrides.items()}},
                             comment=f"tuning plant '{plant.name}': {plant.why}")
    # Tuning runs in parallel (the study's workers) derive the same file in one folder while runners
    # read it: write a complete copy next to it and rename it into place, so that a reader never sees
    # a file half written (a truncated scenario fails the run: "missing [scenario] duration_s").
    if not out.exists() or out.read_text(encoding="utf-8") != body:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{out.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(body)
            os.replace(tmp, out)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    return out


@dataclass(frozen=True)
class RunSpec:
    """One run of J: a scenario file on one tuning plant.  ``check_of`` >= 0 marks a check
    of the run with that index: ``check`` "substep" (the same run with the sub-step
    halved: fragility) or "fixed" (the same run in the fixed-point build)."""

    scenario: Path
    plant: str
    check_of: int = -1
    check: str = ""
    fixed: bool = False


def plant_substep_s(plant_file: Path) -> float:
    """[solver] substep_max_s of a plant file."""
    try:
        return float(ini_text.read_ini(plant_file)["solver"]["substep_max_s"])
    except KeyError:
        raise ValueError(f"{plant_file}: [solver] substep_max_s: missing") from None


#: [drift] keys -> the plant file keys the linear model reads (friction_factor: not in the linear model)
DRIFT_KEYS = {"bulk_modulus_factor": "fluid.bulk_modulus_pa", "mass_factor": "mechanics.mass_kg",
              "motor_time_constant_factor": "motor.time_constant_s",
              "viscous_factor": "mechanics.viscous_friction_n_per_m_per_s",
              "cyl_leakage_factor": "cylinder.internal_leakage_m3_per_s_per_pa",
              "pump_leakage_factor": "pump.leakage_m3_per_s_per_pa"}


def condition_plants_lin(plant_file: Path, scenarios: Sequence[Path]) -> list[tuple[str, linear.PlantLin]]:
    """The linear plants of the tuning runs' conditions, for ASSG's adaptation bounds: for every
    scenario file (a tuning scenario on one tuning plant, the study's condition appended) its
    [plant] overrides, its delay (one control period + [sensor] + [actuator] delay_s) and, for a
    [drift], the plant at t = 0, the end state and the corners (drift_extremes).  Duplicates once."""
    out: dict[tuple, tuple[str, linear.PlantLin]] = {}
    raw = ini_text.read_ini(plant_file)
    for sc in scenarios:
        text = Path(sc).read_text(encoding="utf-8")
        cp = ini_text.read_ini(sc)
        period = float(cp.get("scenario", {}).get("control_period_us", 1000.0)) * 1e-6
        delay = period + float(cp.get("sensor", {}).get("delay_s", 0.0)) + float(cp.get("actuator", {}).get(
            "delay_s", 0.0))
        over = {k: str(v) for k, v in cp.get("plant", {}).items()}
        first, _ = drift_factors(text)
        states = [("t0", first)] + drift_extremes(text) if first else [("plant", {})]
        for name, f in states:
            o = dict(over)
            for dk, factor in f.items():
                key = DRIFT_KEYS.get(dk)
                if key is None:
                    continue
                sec, k = key.split(".", 1)
                base = float(o.get(key, raw.get(sec, {}).get(k, "nan")))
                o[key] = repr(base * factor)
            ident = (tuple(sorted(o.items())), round(delay, 9))
            if ident not in out:
                out[ident] = (f"{Path(sc).stem}:{name}", linear.plant_from_ini(plant_file, delay_s=delay, overrides=o))
    return list(out.values())


def joint_bounds(plants: Sequence[tuple[str, linear.PlantLin]], ctrl: linear.CtrlLin,
                 target_db: float = linear.GM_TARGET_DB, a_max: float = 10.0,
                 responses: "BoundResponses | None" = None) -> linear.GainBounds:
    """ASSG's [adapt] bounds from the condition's plants: kp, ki, kd scaled together by one factor
    a* (the three gains move together in eq. 21), the largest (<= a_max) that keeps the gain
    margin >= target_db on every plant of the set (the worst corner decides); [k0 / 2, k0 a*].
    Below the target, or unstable, on any plant: a* = 1 (upper bounds = the nominal gains).

    ``responses``: the plants' frequency responses on the grid, computed once per set (an
    Objective keeps them) instead of once per candidate.  The search for a* only asks whether the
    margin at a factor is above the target, so a factor stops at the first plant that is below it
    or unstable, and that plant is tried first at the next factor: the same decisions, so the
    same a* and bounds, as evaluating every plant (tests/python/test_tune_bounds.py)."""
    resp = responses if responses is not None and responses.plants is plants else BoundResponses(plants)
    w, gs = resp.w, resp.gs
    order = list(range(len(plants)))

    def margin(f: float, full: bool) -> float:
        c = ctrl.scaled("kp", f).scaled("ki", f).scaled("kd", f)
        cw = c.freqresp(w)
        worst = math.inf
        for k in list(order):
            g = linear.gain_margin_db(gs[k] * cw, w) if linear.is_stable(plants[k][1], c) else -math.inf
            worst = min(worst, g)
            if not full and not worst > target_db:
                order.remove(k)
                order.insert(0, k)
                break
        return worst

    gm0 = margin(1.0, True)
    a = 1.0 if not gm0 > target_db else linear.bisect_factor(lambda f: gm0 if f == 1.0 else margin(f, False),
                                                            target_db, a_max, rel_tol=1e-3)
    b = {}
    for name in ("kp", "ki", "kd"):
        k0 = getattr(ctrl, name)
        hi = max(linear._round_sig(min(k0 * a, linear.GAIN_RANGE[name]), 6, "down"), k0)
        lo = min(linear._round_sig(k0 / 2.0, 6, "up"), k0)
        b[name] = (lo, hi)
    return linear.GainBounds(gm0, b["kp"], b["ki"], b["kd"], (a, a, a))


class BoundResponses:
    """The frequency responses of a set of bound plants on the default grid (joint_bounds)."""

    def __init__(self, plants: Sequence[tuple[str, linear.PlantLin]]):
        self.plants = plants
        self.w = linear.default_grid()
        self.gs = [p.freqresp(self.w) for _, p in plants]


class Objective:
    """J of a candidate {'section.key': value}: the float runner on the tuning scenarios,
    on each of the tuning plants, with the fragility check (module doc)."""

    def __init__(
        self,
        binary: Path,
        controller: str,
        params_file: Path,
        root: Path,
        scenarios: Sequence[str] = TUNE_SCENARIOS,
        plant_lin: linear.PlantLin | None = None,
        plant_file: Path | None = None,
        plants: Sequence[TunePlant] | None = None,
        derived_dir: Path | None = None,
    ):
        self.binary = binary
        self.controller = controller
        self.params_file = params_file
        self.root = root
        self.scenarios = [str(x) for x in scenarios]
        self.plant_file = Path(plant_file) if plant_file is not None else root / DEFAULT_PLANT
        phys = linear.read_plant_physics(self.plant_file)
        self.plants = tuple(plants) if plants is not None else tune_plants(phys)
        # ASSG's bounds: from the linear plants of the tuning runs' conditions (unless one is given)
        self.bound_plants: list[tuple[str, linear.PlantLin]] = []
        self._bound_responses: BoundResponses | None = None
        self.chatter_weight = chatter_weight_m_per_rpm(phys)
        self.half_substep_s = plant_substep_s(self.plant_file) / 2.0
        half = TunePlant("nominal-half-substep", {"solver.substep_max_s": self.half_substep_s},
                         "the nominal plant integrated with half the sub-step (fragility check)")
        # every scenario on every plant (plants outer), then the checks of the nominal runs
        self.runs: list[RunSpec] = [RunSpec(scenario_on_plant(root / sc, p, derived_dir), p.name)
                                    for p in self.plants for sc in scenarios]
        self.runs += [RunSpec(scenario_on_plant(root / sc, half, derived_dir), half.name, check_of=i,
                              check="substep")
                      for i, sc in enumerate(scenarios)]
        # the first scenario on the nominal plant in the fixed-point build
        self.runs.append(RunSpec(self.runs[0].scenario, "nominal-fixed-build", check_of=0, check="fixed", fixed=True))
        self.plant_lin = plant_lin
        if controller in ADAPTIVE and plant_lin is None:
            self.bound_plants = condition_plants_lin(self.plant_file, [r.scenario for r in self.runs
                                                                       if r.check_of < 0])
        self.base = read_ini_flat(params_file)

    def describe(self) -> dict:
        """The objective, for results/tuning.json."""
        return {
            "formula": "J = mean over the scenario x plant runs of rmse_m + chatter_weight_m_per_rpm * "
                       "u_hf_rms_rpm + fragility penalty "
                       f"(+ {PENALTY_FLAG_M:g} m per run with step errors, + {PENALTY_FLAG_M:g} m per run with "
                       f"saturations; a failed run costs {FAIL_RMSE_M:g} m)",
            "scenarios": list(self.scenarios),
            "plants": [{"name": p.name, "overrides": dict(p.overrides), "why": p.why} for p in self.plants],
            "chatter_weight_m_per_rpm": self.chatter_weight,
            "chatter": "u_hf_rms_rpm: RMS of the command after a 2nd-order Butterworth high-pass at "
                       "1/(2 pi tau_m) (the runner's JSON line)",
            "fragility": f"each nominal-plant run again with solver.substep_max_s = {self.half_substep_s:g} s; "
                         f"d = |RMSE(half) / RMSE - 1|; the run's cost grows by "
                         f"{FRAGILITY_SLOPE:g} * RMSE * max(0, d - {FRAGILITY_MAX:g})",
            "fixed_build_check": f"{self.scenarios[0]} on the first plant again in the fixed-point build: "
                                 f"+ {PENALTY_FLAG_M:g} m for saturations, + {PENALTY_FLAG_M:g} m for step "
                                 f"errors, + {PENALTY_FLAG_M:g} m if its RMSE is more than "
                                 f"{100 * FIXED_RMSE_TOL:g} % away from the float build's",
        }

    def sets_for(self, cand: Mapping[str, float]) -> dict[str, float]:
        """The --set options of a candidate (with ASSG's gain-margin bounds)."""
        sets = derive_sets(self.controller, cand)
        if self.controller in ADAPTIVE and "adapt.kp_min" not in sets:
            sets.update(self.assg_bounds(sets).as_sets())
        return sets

    def assg_bounds(self, cand: Mapping[str, float]) -> linear.GainBounds:
        p = dict(self.base)
        p.update(cand)
        ctrl = linear.ctrl_from_params(p, with_smc=True)
        if self.plant_lin is not None:  # a single plant given: the per-gain rule of linear.py
            return linear.adaptation_bounds(self.plant_lin, ctrl)
        if self._bound_responses is None:
            self._bound_responses = BoundResponses(self.bound_plants)
        return joint_bounds(self.bound_plants, ctrl, responses=self._bound_responses)

    def jobs(self, sets: Mapping[str, float], fixed: bool = False, params_file: Path | None = None) -> list[SilJob]:
        return [
            SilJob(scenario=r.scenario, controller=self.controller, fixed=fixed or r.fixed,
                   params=params_file or self.params_file, plant=self.plant_file,
                   sets=run_sets(self.controller, r.scenario, sets), tag=r.plant)
            for r in self.runs
        ]

    @staticmethod
    def combine(
        results: Sequence[dict | SilError],
        runs: Sequence[RunSpec] | None = None,
        chatter_weight: float = 0.0,
    ) -> tuple[float, list[dict]]:
        """J: the mean cost of the runs that are not checks (module doc), and per run what
        went into it (the checks add to the cost of the run they check)."""
        if runs is None:
            runs = [RunSpec(Path(), "nominal")] * len(results)
        cost: dict[int, float] = {}
        info: list[dict] = []
        for i, (r, spec) in enumerate(zip(results, runs)):
            if isinstance(r, SilError) or r is None:
                info.append({"plant": spec.plant, "failed": True,
                             "error": r.reason if isinstance(r, SilError) else "no result"})
                if spec.check_of < 0:
                    cost[i] = FAIL_RMSE_M
                continue
            row = {k: r[k] for k in ("scenario", "rmse_m", "saturations", "step_errors")}
            row["plant"] = spec.plant
            row["steps_run"] = int(r.get("steps_run", r.get("steps", 0)))
            rmse = float(r["rmse_m"])
            if spec.check_of >= 0:
                info.append(row)
                continue
            hf = float(r.get("u_hf_rms_rpm", 0.0))
            j = rmse + chatter_weight * hf
            if not math.isfinite(j):
                j = FAIL_RMSE_M
            if int(r["step_errors"]) > 0:
                j += PENALTY_FLAG_M
            if int(r["saturations"]) > 0:
                j += PENALTY_FLAG_M
            row["u_hf_rms_rpm"] = hf
            cost[i] = j
            info.append(row)
        # the checks
        for i, spec in enumerate(runs):
            k = spec.check_of
            if k < 0 or k not in cost or "u_hf_rms_rpm" not in info[k]:
                continue
            base = float(info[k]["rmse_m"])
            if spec.check == "fixed":
                r = info[i]
                if r.get("failed"):
                    pen = FAIL_RMSE_M
                else:
                    ratio = float(r["rmse_m"]) / base if base > 0 else math.inf
                    pen = PENALTY_FLAG_M * ((int(r["saturations"]) > 0) + (int(r["step_errors"]) > 0)
                                            + (not abs(ratio - 1.0) <= FIXED_RMSE_TOL))
                    info[k]["fixed_rmse_ratio"] = ratio
                info[k]["fixed_check_m"] = pen
                cost[k] += pen
                continue
            if info[i].get("failed"):
                pen = FAIL_RMSE_M
                info[k]["substep_change"] = math.inf
            else:
                d = abs(float(info[i]["rmse_m"]) / base - 1.0) if base > 0 else math.inf
                pen = FRAGILITY_SLOPE * base * max(0.0, d - FRAGILITY_MAX) if math.isfinite(d) else FAIL_RMSE_M
                info[k]["substep_change"] = d
            info[k]["fragility_m"] = pen
            cost[k] += pen
        for k, j in cost.items():
            info[k]["cost_m"] = j
        return float(np.mean([cost[k] for k in sorted(cost)])), info

    def _combine(self, res: Sequence[dict | SilError], runs: Sequence[RunSpec] | None = None) -> tuple[float, list[dict]]:
        return self.combine(res, self.runs if runs is None else runs, self.chatter_weight)

    @property
    def main_runs(self) -> list[int]:
        """The indices of the runs of J that are not checks (scenarios x tuning plants)."""
        return [i for i, r in enumerate(self.runs) if r.check_of < 0]

    def evaluate(self, cand: Mapping[str, float], workers: int = 1, fixed: bool = False, checks: bool = True,
                 abort: "AbortRule | None" = None) -> tuple[float, list[dict]]:
        """J of a candidate.  ``checks=False``: the scenario x plant runs only (no fragility
        and fixed-build check: the search's J, the checks run on the finalists).  ``abort``
        (with checks=False): the runs go one after the other, each with its --abort-above
        threshold; the first run that aborts ends the evaluation, and J is the rule's value
        for an aborted candidate (above every candidate that ran to the end)."""
        sets = self.sets_for(cand)
        jobs = self.jobs(sets, fixed)
        if checks and abort is None:
            res = silrun.run_many(self.binary, jobs, workers=workers, root=self.root, raise_errors=False)
            return self._combine(res)
        idx = self.main_runs
        runs = [self.runs[i] for i in idx]
        if abort is None:
            res = silrun.run_many(self.binary, [jobs[i] for i in idx], workers=workers, root=self.root,
                                  raise_errors=False)
            return self._combine(res, runs)
        res: list = []
        done_steps = 0
        for n, i in enumerate(idx):
            job = dataclasses.replace(jobs[i], abort_above_m=abort.thresholds[n])
            try:
                r = silrun.run_job(self.binary, job, self.root)
            except SilError as exc:
                r = exc
            res.append(r)
            if isinstance(r, dict) and r.get("aborted"):
                done_steps += int(r["steps_run"])
                total = sum(int(x["steps"]) for x in res if isinstance(x, dict))
                total += int(r["steps"]) * (len(idx) - len(res))  # the runs not started (an estimate)
                _, info = self._combine(res, runs[: len(res)])
                info[-1]["aborted"] = True
                info[-1]["steps_run"] = int(r["steps_run"])
                return abort.value(done_steps / max(total, 1)), info
            if isinstance(r, dict):
                done_steps += int(r["steps"])
        return self._combine(res, runs)

    def evaluate_file(self, params_file: Path, fixed: bool = False, workers: int = 2) -> tuple[float, list[dict]]:
        res = silrun.run_many(
            self.binary, self.jobs({}, fixed, params_file), workers=workers, root=self.root, raise_errors=False
        )
        return self._combine(res)


@dataclass(frozen=True)
class AbortRule:
    """Early abort of a hopeless candidate: run n of J stops (the runner's --abort-above)
    once its RMSE is sure to exceed thresholds[n] = factor x the incumbent's cost of that run.
    A candidate whose runs all finish has an RMSE below factor x the incumbent's cost in every run; an
    aborted one gets
    factor x J(incumbent) x (2 - f), f the share of the steps it ran: above all of those,
    and the earlier it fails the worse it ranks (CMA-ES needs the ranking only)."""

    thresholds: tuple[float, ...]
    j_floor: float

    def value(self, share_done: float) -> float:
        return self.j_floor * (2.0 - min(max(share_done, 0.0), 1.0))

    @staticmethod
    def from_incumbent(info: Sequence[dict], factor: float) -> "AbortRule | None":
        """The rule for the incumbent's per-run costs (info of its checks=False evaluation)."""
        costs = [float(r["cost_m"]) for r in info if "cost_m" in r]  # the runs of J (a check has none)
        if not costs or not all(math.isfinite(c) and 0 < c < FAIL_RMSE_M for c in costs):
            return None
        return AbortRule(tuple(factor * c for c in costs), factor * float(np.mean(costs)))


def summarise_runs(info: Sequence[dict]) -> dict:
    """Per tuning plant: the mean RMSE [m], u_hf [rpm] and fragility penalty [m] of the
    runs of a list of combine() rows, and the largest sub-step change (nominal plant)."""
    out: dict = {}
    for r in info:
        if r.get("failed") or "cost_m" not in r:
            continue
        d = out.setdefault(r.get("plant", "nominal"), {"rmse_m": [], "u_hf_rms_rpm": [], "fragility_m": [],
                                                       "substep_change": []})
        d["rmse_m"].append(r["rmse_m"])
        d["u_hf_rms_rpm"].append(r["u_hf_rms_rpm"])
        if "fragility_m" in r:
            d["fragility_m"].append(r["fragility_m"])
            d["substep_change"].append(r["substep_change"])
        if "fixed_check_m" in r:
            d["fixed_check_m"] = r["fixed_check_m"]
            d["fixed_rmse_ratio"] = r.get("fixed_rmse_ratio", math.nan)
    res = {}
    for k, d in out.items():
        res[k] = {q: float(np.mean(d[q])) for q in ("rmse_m", "u_hf_rms_rpm")}
        if d["fragility_m"]:
            res[k]["fragility_m"] = float(np.mean(d["fragility_m"]))
            res[k]["substep_change_max"] = float(max(d["substep_change"]))
        if "fixed_check_m" in d:
            res[k]["fixed_check_m"] = float(d["fixed_check_m"])
            res[k]["fixed_rmse_ratio"] = float(d["fixed_rmse_ratio"])
    return res


# ------------------------------------------------------------------ acceptance gate
#: the gate's scenarios: neither tuning nor evaluation scenarios (docs/sil.md, "Tuning: the acceptance gate")
GATE_SCENARIOS = ("scenarios/gate/gate_multisine.ini", "scenarios/gate/gate_steps.ini",
                  "scenarios/gate/gate_trapezoid.ini")
#: the scenario whose holds get the spectral test, and the one run on the plant's extremes
GATE_SPECTRAL = "gate_steps"
GATE_EXTREMES_ON = "gate_trapezoid"
#: The limits below were set on the 72 files of the committed study (docs/notes/tuning_cost.md, "The
#: gate's limits"): the files that ran the evaluation stably stay below 70 % of each limit, the six
#: that oscillate there exceed at least two of the three (the spectral one by 6x or more).
#: command above the motor bandwidth: at most GATE_HF_RATIO x the candidate's largest u_hf in its own
#: tuning runs, or GATE_HF_MIN_RPM, whichever is larger
GATE_HF_RATIO = 20.0
GATE_HF_MIN_RPM = 30.0
#: error energy: RMSE at most GATE_RMSE_RATIO x the candidate's largest RMSE in its own tuning runs
GATE_RMSE_RATIO = 20.0
#: a sustained oscillation: a spectral peak of the error in the second half of a hold of the step
#: train (2 Hz to Nyquist, Hann window) above GATE_OSC_REL x the candidate's largest RMSE in its own
#: tuning runs (a friction limit cycle of the plant stays below it, an unstable loop does not)
GATE_OSC_REL = 3.0
GATE_OSC_FMIN_HZ = 2.0


def drift_factors(text: str) -> tuple[dict[str, float], dict[str, float]]:
    """The [drift] factors of a scenario text at t = 0 and at the end (first and last group of each key)."""
    sec, first, last = None, {}, {}
    for line in text.splitlines():
        t = line.strip()
        if t.startswith("[") and t.endswith("]"):
            sec = t[1:-1].strip()
        elif sec == "drift" and "=" in t and not t.startswith((";", "#")):
            k, v = (x.strip() for x in t.split("=", 1))
            groups = v.replace(",", " ").split()
            if groups:
                first[k], last[k] = float(groups[0].split(":")[1]), float(groups[-1].split(":")[1])
    return first, last


def with_drift_held(text: str, factors: Mapping[str, float]) -> str:
    """The scenario text with each [drift] key held at ``factors`` from t = 0."""
    return ini_text.set_keys(text, {"drift": {k: f"0:{v:g}" for k, v in factors.items()}})


def drift_extremes(text: str) -> list[tuple[str, dict[str, float]]]:
    """The extremes of a condition's plant from its [drift] section: the end state held from
    t = 0 (when the plant drifts), and the corners, each drifting factor at 1 (the plant file)
    or at its end value (the mismatch corners; the all-end corner is the end state)."""
    import itertools

    first, last = drift_factors(text)
    moving = [k for k in last if last[k] != 1.0]
    out = []
    if any(first[k] != last[k] for k in last):
        out.append(("drift-end", dict(last)))
    for combo in itertools.product((False, True), repeat=len(moving)):
        if all(combo):
            continue
        f = {k: (last[k] if on else 1.0) for k, on in zip(moving, combo)}
        f.update({k: last[k] for k in last if k not in moving})
        name = "corner-" + "-".join(f"{k.replace('_factor', '')}{v:g}" for k, v in f.items() if k in moving)
        out.append((name, f))
    return out


def box_corners(phys: linear.PlantPhysics) -> tuple[TunePlant, ...]:
    """The two corners of the sweep's uncertainty box: slow (soft oil, heaviest mass) and fast."""
    return (
        TunePlant("corner-slow", {"fluid.bulk_modulus_pa": round_sig(phys.beta_pa * BULK_MODULUS_FACTOR[0]),
                                  "mechanics.mass_kg": MASS_KG[1]}, "bulk modulus x 0.7, mass 50 kg"),
        TunePlant("corner-fast", {"fluid.bulk_modulus_pa": round_sig(phys.beta_pa * BULK_MODULUS_FACTOR[1]),
                                  "mechanics.mass_kg": MASS_KG[0]}, "bulk modulus x 1.3, mass 10 kg"),
    )


@dataclass(frozen=True)
class GateRun:
    name: str
    scenario: Path
    spectral: bool = False


def hold_oscillation(csv_path: Path) -> tuple[float, float]:
    """The largest spectral peak [m] (and its frequency [Hz]) of the tracking error in the second
    half of the holds of a run (reference constant for at least 0.4 s), 2 Hz to Nyquist."""
    a = np.genfromtxt(csv_path, delimiter=",", names=True)
    t, r, e = a["t_s"], a["ref_m"], a["err_m"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    still = np.concatenate([[False], np.abs(np.diff(r)) < 1e-12])
    best = (0.0, 0.0)
    i, n = 0, len(t)
    while i < n:
        if not still[i]:
            i += 1
            continue
        j = i
        while j < n and still[j]:
            j += 1
        if (j - i) * dt >= 0.4:
            w = e[i + (j - i) // 2: j]
            w = w - np.mean(w)
            win = np.hanning(len(w))
            amp = 2.0 * np.abs(np.fft.rfft(w * win)) / np.sum(win)
            f = np.fft.rfftfreq(len(w), dt)
            band = f >= GATE_OSC_FMIN_HZ
            if np.any(band):
                k = int(np.argmax(np.where(band, amp, 0.0)))
                if amp[k] > best[0]:
                    best = (float(amp[k]), float(f[k]))
        i = j
    return best


class Gate:
    """The acceptance gate of a tuned candidate (docs/sil.md, "Tuning: the acceptance gate"):
    the gate scenarios on the condition's plant, the extremes run (GATE_EXTREMES_ON) on the
    corners of the uncertainty box and, for a drifting plant, every gate scenario with the
    drift's end state held from t = 0.  A candidate passes when no run fails or reports step
    errors, every run's command above the motor bandwidth and RMSE stay within the ratios to
    its own tuning runs, and no hold of the step train shows a sustained oscillation."""

    def __init__(self, binary: Path, controller: str, root: Path, scenarios: Sequence[str | Path] = GATE_SCENARIOS,
                 plant_file: Path | None = None, derived_dir: Path | None = None,
                 extremes: Sequence[TunePlant] | None = None):
        self.binary, self.controller, self.root = binary, controller, root
        self.plant_file = Path(plant_file) if plant_file is not None else root / DEFAULT_PLANT
        if extremes is None:  # the plant file's: the corners of the uncertainty box
            extremes = box_corners(linear.read_plant_physics(self.plant_file))
        d = derived_dir if derived_dir is not None else _derived_dir()
        d.mkdir(parents=True, exist_ok=True)
        runs: list[GateRun] = []
        for sc in scenarios:
            path = Path(sc) if Path(sc).is_absolute() else root / sc
            stem = path.stem
            spectral = stem == GATE_SPECTRAL
            runs.append(GateRun(stem, path, spectral=spectral))
            text = path.read_text(encoding="utf-8")
            for name, f in drift_extremes(text):
                if name != "drift-end" and stem != GATE_EXTREMES_ON:
                    continue  # the corners on one scenario, the end state on all
                out = d / f"{path.parent.name}_{stem}@{name}.ini"
                _write_atomic(out, with_drift_held(text, f))
                runs.append(GateRun(f"{stem}@{name}", out, spectral=spectral))
            if stem == GATE_EXTREMES_ON:
                for p in extremes:
                    runs.append(GateRun(f"{stem}@{p.name}", scenario_on_plant(path, p, d)))
        self.runs = tuple(runs)
        self.csv_dir = d

    def describe(self) -> dict:
        return {"runs": [r.name for r in self.runs], "hf_ratio": GATE_HF_RATIO, "hf_min_rpm": GATE_HF_MIN_RPM,
                "rmse_ratio": GATE_RMSE_RATIO, "osc_rel": GATE_OSC_REL, "osc_fmin_hz": GATE_OSC_FMIN_HZ}

    def check(self, sets: Mapping[str, float], params_file: Path, own: Sequence[dict]) -> dict:
        """The verdict on one candidate (its --set options over params_file); ``own``: the rows
        of its tuning runs (Objective.combine's info)."""
        base = [r for r in own if "cost_m" in r and not r.get("failed")]
        hf_own = max((float(r.get("u_hf_rms_rpm", 0.0)) for r in base), default=0.0)
        rmse_own = max((float(r["rmse_m"]) for r in base), default=math.inf)
        hf_lim = max(GATE_HF_RATIO * hf_own, GATE_HF_MIN_RPM)
        rmse_lim = GATE_RMSE_RATIO * rmse_own
        reasons, rows = [], []
        for g in self.runs:
            csv = None
            if g.spectral:
                fd, tmp = tempfile.mkstemp(dir=self.csv_dir, prefix=".gate-", suffix=".csv")
                os.close(fd)
                csv = Path(tmp)
            try:
                r = silrun.run(self.binary, g.scenario, self.controller, params=params_file, plant=self.plant_file,
                               sets=run_sets(self.controller, g.scenario, sets), root=self.root, csv=csv)
            except SilError as exc:
                reasons.append(f"{g.name}: the run failed ({exc.reason})")
                rows.append({"run": g.name, "failed": True})
                continue
            finally:
                if csv is not None and not csv.exists():
                    csv = None
            row = {"run": g.name, "rmse_m": r["rmse_m"], "u_hf_rms_rpm": r["u_hf_rms_rpm"],
                   "step_errors": r["step_errors"]}
            if int(r["step_errors"]) > 0:
                reasons.append(f"{g.name}: {r['step_errors']} step errors")
            if not float(r["u_hf_rms_rpm"]) <= hf_lim:
                reasons.append(f"{g.name}: {r['u_hf_rms_rpm']:.4g} rpm above the motor bandwidth (limit {hf_lim:.4g}: "
                               f"{GATE_HF_RATIO:g} x its tuning runs' {hf_own:.4g})")
            if not float(r["rmse_m"]) <= rmse_lim:
                reasons.append(f"{g.name}: RMSE {r['rmse_m'] * 1e3:.4g} mm (limit {rmse_lim * 1e3:.4g} mm: "
                               f"{GATE_RMSE_RATIO:g} x its tuning runs' {rmse_own * 1e3:.4g} mm)")
            if csv is not None:
                try:
                    amp, f = hold_oscillation(csv)
                finally:
                    with contextlib.suppress(OSError):
                        csv.unlink()
                row["hold_peak_m"], row["hold_peak_hz"] = amp, f
                if not amp <= GATE_OSC_REL * rmse_own:
                    reasons.append(f"{g.name}: sustained oscillation in the holds, {amp * 1e3:.3g} mm at {f:.3g} Hz "
                                   f"(limit {GATE_OSC_REL * rmse_own * 1e3:.3g} mm: {GATE_OSC_REL:g} x its tuning "
                                   f"runs' RMSE)")
            rows.append(row)
        return {"passed": not reasons, "reasons": reasons, "runs": rows}


def _write_atomic(out: Path, body: str) -> None:
    if out.exists() and out.read_text(encoding="utf-8") == body:
        return
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(body)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def gate_candidate(gate: Gate, sets: Mapping[str, float], params_file: Path, own: Sequence[dict]) -> dict:
    """The gate's verdict on one candidate (a module-level function, so that Dask can ship it)."""
    return gate.check(sets, params_file, own)


# --------------------------------------------------------------------- optimiser
#: evaluations of J per tuned parameter at most (the budget grows with the dimension); the restarts
#: stop earlier once two CMA-ES runs agree (ipop_search)
BUDGET_PER_PARAM = 300
#: plateau rule: stop when the best J has improved by less than PLATEAU_REL (relative)
#: over the last plateau_generations(d, population) CMA-ES generations
PLATEAU_REL = 1e-3


def plateau_generations(d: int, population: int) -> int:
    """The history window of CMA-ES's usual TolHistFun rule, 10 + ceil(30 d / lambda)
    generations (Hansen, "The CMA Evolution Strategy: A Tutorial", B.3)."""
    return 10 + math.ceil(30 * d / population)
#: CMA-ES step size in the unit cube
CMA_SIGMA0 = 0.15
#: how many of the search's best distinct points get the checks (fragility, fixed build) at the end
FINALISTS = 6
#: when the checks run: in every evaluation, for the candidates that beat the incumbent, on the finalists only
CHECKS = ("every", "improving", "final")
#: a search run stops once its RMSE is sure to exceed ABORT_FACTOR x the incumbent's cost of that run
ABORT_FACTOR = 2.0

#: map_fn(fn, [args, ...]) -> [fn(*args), ...]: how candidates are evaluated in parallel
MapFn = Callable[[Callable, Sequence[tuple]], list]


def thread_map(workers: int) -> MapFn:
    """Evaluate candidates over ``workers`` threads, each waiting on its runner processes."""

    def _map(fn, args):
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            return list(pool.map(lambda a: fn(*a), args))

    return _map


def eval_candidate(obj: "Objective", cand: Mapping[str, float], checks: bool = True,
                   abort: "AbortRule | None" = None) -> tuple[float, list[dict]]:
    """J of one candidate (a module-level function, so that Dask can ship it)."""
    return obj.evaluate(cand, workers=1, checks=checks, abort=abort)


def budget_for(d: int, per_param: int = BUDGET_PER_PARAM) -> int:
    return max(10, per_param * d)


class Progress:
    def __init__(self, name: str, budget: int, log: Callable[[str], None] = print, every_s: float = 10.0):
        self.name, self.budget, self.log, self.every_s = name, budget, log, every_s
        self.done = 0
        self.best = math.inf
        self.t0 = time.perf_counter()
        self.t_last = -math.inf

    def tick(self, js: Sequence[float], stage: str, force: bool = False) -> None:
        self.done += len(js)
        self.best = min([self.best, *js])
        now = time.perf_counter()
        if force or now - self.t_last >= self.every_s:
            self.t_last = now
            self.log(f"  [{self.name}] {stage:7s} {self.done:4d}/{self.budget} evaluations, "
                     f"best J {self.best * 1e3:.4f} mm, {now - self.t0:5.0f} s")


def cma_search(
    evaluate: Callable[[list[np.ndarray]], list[float]],
    u0: np.ndarray,
    j0: float,
    budget: int,
    seed: int,
    progress: Progress | None = None,
    sigma0: float = CMA_SIGMA0,
    population: int | None = None,
    tol_rel: float | None = None,
) -> dict:
    """One CMA-ES run (the ``cmaes`` package) in the unit cube from u0, until ``budget``
    evaluations are spent, or it has converged: with ``tol_rel`` None the old plateau rule
    (the best J improved by less than PLATEAU_REL over plateau_generations() generations:
    "plateau", the end of the search); with ``tol_rel`` the same window as the stop of one run
    of a restart strategy ("converged": TolHistFun, the best J moved by at most tol_rel over
    plateau_generations() generations), or the step size sigma * sqrt(max diag C) below
    TOL_X, or the package's own stop.  Returns the best point it saw (u0 with j0 if nothing beat it)."""
    from cmaes import CMA

    d = len(u0)
    opt = CMA(mean=np.clip(u0, 0.0, 1.0), sigma=sigma0, bounds=np.array([[0.0, 1.0]] * d), seed=seed,
              population_size=population)
    best_u, best_j = np.array(u0, dtype=float), float(j0)
    used, history = 0, [best_j]
    stop = "budget"
    while used + opt.population_size <= budget:
        xs = [opt.ask() for _ in range(opt.population_size)]
        js = evaluate(xs)
        used += len(xs)
        opt.tell(list(zip(xs, js)))
        for x, j in zip(xs, js):
            if j < best_j:
                best_u, best_j = np.array(x), float(j)
        history.append(best_j)
        if progress:
            progress.tick(js, "cma-es")
        window = plateau_generations(d, opt.population_size)
        if tol_rel is None:
            if len(history) > window:
                old = history[-1 - window]
                if old - best_j <= PLATEAU_REL * abs(old):
                    stop = "plateau"
                    break
        else:
            # TolHistFun on the best J so far: it moved by at most tol_rel (relative) over the window
            if len(history) > window and history[-1 - window] - best_j <= tol_rel * abs(history[-1 - window]):
                stop = "converged"
                break
            if opt._sigma * math.sqrt(float(np.max(np.diag(opt._C)))) < TOL_X:
                stop = "converged"
                break
        if opt.should_stop():
            stop = "converged"
            break
    return {"best_u": best_u, "best_j": best_j, "evaluations": used, "generations": len(history) - 1,
            "stop": stop, "best_j_per_generation": history, "population": opt.population_size}


#: the convergence test of one CMA-ES run: relative spread of J, and the step size in the unit cube
TOL_FUN_REL = 1e-3
TOL_X = 1e-3
#: IPOP: each restart doubles the population and starts from a random point of the cube with this step size
RESTART_SIGMA = 0.3
#: the search has converged when this many CMA-ES runs ended within AGREE_REL of the best J
AGREE_RUNS = 2
AGREE_REL = 1e-3
#: share of the budget kept for the polish (bounded Nelder-Mead from the best point)
POLISH_SHARE = 0.15
POLISH_STEP = 0.02


def ipop_search(
    evaluate: Callable[[list[np.ndarray]], list[float]],
    u0: np.ndarray,
    j0: float,
    budget: int,
    seed: int,
    progress: Progress | None = None,
) -> dict:
    """IPOP-CMA-ES (Auger & Hansen 2005): CMA-ES from u0, then restarts from random points
    of the cube (seeded) with the population doubled each time, each run to its
    convergence test (cma_search with TOL_FUN_REL); the search stops when AGREE_RUNS runs
    ended within AGREE_REL of the best J ("converged") or when (1 - POLISH_SHARE) of the
    budget is spent ("budget").  Then a bounded Nelder-Mead (scipy) polishes the best
    point with the rest of the budget.  Returns the best point of all."""
    rng = np.random.default_rng(seed)
    d = len(u0)
    best_u, best_j = np.array(u0, dtype=float), float(j0)
    search_budget = max(1, int(round(budget * (1.0 - POLISH_SHARE))))
    used, runs, history = 0, [], [best_j]
    lam = None
    mean, sigma = np.array(u0, dtype=float), CMA_SIGMA0
    stop = "budget"
    k = 0
    while True:
        left = search_budget - used
        pop = lam or (4 + int(3 * math.log(d)))
        if left < pop:
            break
        r = cma_search(evaluate, mean, best_j if k == 0 else math.inf, left, seed + 7919 * k, progress,
                       sigma0=sigma, population=pop, tol_rel=TOL_FUN_REL)
        used += r["evaluations"]
        history += r["best_j_per_generation"][1:]
        runs.append({"population": r["population"], "evaluations": r["evaluations"], "best_j": r["best_j"],
                     "stop": r["stop"]})
        if r["best_j"] < best_j:
            best_u, best_j = r["best_u"], r["best_j"]
        if sum(1 for x in runs if x["best_j"] <= best_j * (1.0 + AGREE_REL)) >= AGREE_RUNS:
            stop = "converged"
            break
        k += 1
        lam = 2 * r["population"]
        mean, sigma = rng.uniform(0.0, 1.0, d), RESTART_SIGMA
    pol = polish(evaluate, best_u, best_j, budget - used, progress)
    used += pol["evaluations"]
    gain = (best_j - pol["best_j"]) / best_j if best_j > 0 and math.isfinite(best_j) else 0.0
    if pol["best_j"] < best_j:
        best_u, best_j = pol["best_u"], pol["best_j"]
    history.append(best_j)
    return {"best_u": best_u, "best_j": best_j, "evaluations": used, "generations": len(history) - 1,
            "stop": stop, "best_j_per_generation": history, "restarts": runs, "polish_evaluations":
            pol["evaluations"], "polish_gain_rel": gain}


def polish(evaluate: Callable[[list[np.ndarray]], list[float]], u0: np.ndarray, j0: float, budget: int,
           progress: Progress | None = None, method: str = "Nelder-Mead") -> dict:
    """A bounded local search (scipy: Nelder-Mead with an initial simplex of POLISH_STEP,
    or Powell) from u0 in the unit cube, at most ``budget`` evaluations, one at a time."""
    from scipy.optimize import minimize

    best = {"u": np.array(u0, dtype=float), "j": float(j0), "n": 0}
    d = len(u0)
    if budget < d + 1 or not math.isfinite(j0):
        return {"best_u": best["u"], "best_j": best["j"], "evaluations": 0}

    class _Out(Exception):
        pass

    def f(x):
        if best["n"] >= budget:
            raise _Out
        j = float(evaluate([np.clip(np.asarray(x, dtype=float), 0.0, 1.0)])[0])
        best["n"] += 1
        if progress:
            progress.tick([j], "polish")
        if j < best["j"]:
            best["u"], best["j"] = np.clip(np.asarray(x, dtype=float), 0.0, 1.0), j
        return j

    opts: dict = {"maxfev": budget}
    if method == "Nelder-Mead":
        sim = [np.array(u0, dtype=float)]
        for i in range(d):
            v = np.array(u0, dtype=float)
            v[i] = v[i] + POLISH_STEP if v[i] + POLISH_STEP <= 1.0 else v[i] - POLISH_STEP
            sim.append(v)
        opts.update(initial_simplex=np.array(sim), xatol=TOL_X, fatol=TOL_FUN_REL * abs(j0))
    else:
        opts.update(xtol=TOL_X, ftol=TOL_FUN_REL, direc=np.eye(d) * POLISH_STEP * 5)
    with contextlib.suppress(_Out):
        minimize(f, np.array(u0, dtype=float), method=method, bounds=[(0.0, 1.0)] * d, options=opts)
    return {"best_u": best["u"], "best_j": best["j"], "evaluations": best["n"]}


# ------------------------------------------------------------------ one controller
def tune_controller(
    controller: str,
    *,
    binary: Path,
    root: Path,
    init_file: Path,
    plant_file: Path,
    budget: int | None = None,
    seed: int,
    workers: int = 2,
    log: Callable[[str], None] = print,
    candidates: Mapping[str, Mapping[str, float]] | None = None,
    scenarios: Sequence[str] = TUNE_SCENARIOS,
    plants: Sequence[TunePlant] | None = None,
    map_fn: MapFn | None = None,
    derived_dir: Path | None = None,
    budget_per_param: int = BUDGET_PER_PARAM,
    label: str | None = None,
    search: str = "ipop",
    checks: str = "improving",
    abort_factor: float | None = ABORT_FACTOR,
    finalists: int = FINALISTS,
    gate: "Gate | None" = None,
) -> dict:
    """Tune one controller.  The candidate set is evaluated first: the initial file
    (the incumbent), the hand-set start and ``candidates`` (name -> runner keys, e.g. the
    nested points of the simpler controllers' best); CMA-ES then starts from the best
    of them.  The result is the best point of all, so J(result) <= J(every candidate)."""
    space = spaces_for(plant_file)[controller]
    obj = Objective(binary, controller, init_file, root, scenarios=scenarios, plant_file=plant_file,
                    plants=plants, derived_dir=derived_dir)
    mapper = map_fn or thread_map(workers)
    budget = budget if budget is not None else budget_for(len(space), budget_per_param)
    name = label or controller
    t0 = time.perf_counter()

    def decode(u: np.ndarray) -> dict[str, float]:
        return {dm.key: dm.from_unit(x) for dm, x in zip(space, u)}

    start = {dm.key: dm.x0 for dm in space}
    cands: dict[str, dict[str, float]] = {"initial_file": {}, "hand_set_start": start}
    for k, v in (candidates or {}).items():
        cands[k] = dict(v)
    names = list(cands)
    if checks not in CHECKS:
        raise ValueError(f"checks: {checks!r} is not one of {', '.join(CHECKS)}")
    # the checks in every evaluation (the old objective), for the candidates that beat the
    # incumbent (so the incumbent always has them), or on the finalists only
    during, lazy = checks == "every", checks == "improving"
    stats = {"evaluations": 0, "aborted": 0, "runs": 0, "steps": 0, "final_runs": 0, "final_steps": 0,
             "checked": 0}
    archive: dict[tuple, tuple[float, dict[str, float]]] = {}

    def account(info: Sequence[dict], final: bool = False) -> None:
        n = sum(1 for r in info if not r.get("failed"))
        st = sum(int(r.get("steps_run", 0)) for r in info)
        stats["final_runs" if final else "runs"] += n
        stats["final_steps" if final else "steps"] += st

    res0 = mapper(eval_candidate, [(obj, cands[k], during or lazy, None) for k in names])
    for r in res0:
        account(r[1])
    cand_j = {k: float(r[0]) for k, r in zip(names, res0)}
    log(f"[{name}] {len(space)} parameters, budget {budget}, seed {seed}; candidates: "
        + ", ".join(f"{k} J = {cand_j[k] * 1e3:.4f} mm" for k in names))
    best_name = min(names, key=lambda k: (cand_j[k], names.index(k)))
    full_best = dict(obj.base)
    full_best.update(derive_sets(controller, cands[best_name]))
    u0 = to_space(space, full_best)
    prog = Progress(name, budget, log)
    prog.best = cand_j[best_name]
    inc = {"j": cand_j[best_name], "info": res0[names.index(best_name)][1]}

    def evaluate(us: list[np.ndarray]) -> list[float]:
        rule = None
        if abort_factor is not None and not during:
            rule = AbortRule.from_incumbent(inc["info"], abort_factor)
        pts = [decode(u) for u in us]
        out = [(float(j), info) for j, info in mapper(eval_candidate, [(obj, p, during, rule) for p in pts])]
        if lazy:
            # the checks for the candidates that would become the incumbent: J with the checks
            better = [n for n, (j, info) in enumerate(out) if j < inc["j"] and not any(r.get("aborted") for r in info)]
            for n, r in zip(better, mapper(eval_candidate, [(obj, pts[n], True, None) for n in better])):
                account(r[1], final=True)  # all its runs again (the scenario x plant runs too)
                out[n] = (float(r[0]), out[n][1])  # J with the checks; the runs' own costs for the thresholds
                stats["checked"] += 1
        js = []
        for p, (j, info) in zip(pts, out):
            stats["evaluations"] += 1
            account(info)
            if any(r.get("aborted") for r in info):
                stats["aborted"] += 1
            else:
                key = tuple(sorted(p.items()))
                if key not in archive or j < archive[key][0]:
                    archive[key] = (j, p)
                if j < inc["j"]:
                    inc["j"], inc["info"] = j, info
            js.append(j)
        return js

    if all(_all_failed(r[1]) for r in res0):
        # no candidate ran: there is nothing to search from and nothing to write
        raise TuneError(f"{name}: every run of every candidate failed; the runner says: "
                        f"{_first_error(res0[0][1])}")
    if search == "cma":
        res = cma_search(evaluate, u0, cand_j[best_name], budget, seed, prog)
    else:
        res = ipop_search(evaluate, u0, cand_j[best_name], budget, seed, prog)
    # the finalists: the candidates and the best distinct points of the search, each with the
    # checks (the full J); the best of them is written
    pool = {f"candidate {k}": cands[k] for k in names}
    ranked = sorted(archive.values(), key=lambda t: t[0])
    for n, (_, p) in enumerate(ranked[:finalists]):
        pool[f"search #{n + 1}"] = p
    fin_info: dict[str, list[dict]] = {}
    fres = mapper(eval_candidate, [(obj, p, True, None) for p in pool.values()])
    for k, r in zip(pool, fres):
        account(r[1], final=True)
        fin_info[k] = r[1]
    final_j = {k: float(r[0]) for k, r in zip(pool, fres)}
    order = sorted(pool, key=lambda k: (final_j[k], list(pool).index(k)))
    verdicts: dict[str, dict] = {}
    if gate is not None:
        # every finalist through the gate (in parallel); the best J that passes is written
        vs = mapper(gate_candidate, [(gate, obj.sets_for(pool[k]), obj.params_file, fin_info.get(k, []))
                                     for k in order])
        verdicts = dict(zip(order, vs))
        passed = [k for k in order if verdicts[k]["passed"]]
        if not passed:
            raise TuneError(f"{name}: none of the {len(order)} finalists passed the acceptance gate; the best "
                            f"({order[0]}): " + "; ".join(verdicts[order[0]]["reasons"][:3]))
        pick = passed[0]
    else:
        pick = order[0]
    best = pool[pick]
    origin = pick[len("candidate "):] if pick.startswith("candidate ") else ("cma-es" if search == "cma" else
                                                                             "ipop-cma-es+polish")
    # exactly what J was computed with (for ASSG with the gain-margin bounds, also for the
    # initial file's point {}): the file written gets these keys, so it gives the same J
    sets = obj.sets_for(best)
    j_best, info_best = obj.evaluate(best, workers=workers)  # what went into the best J, per run
    account(info_best, final=True)
    cand_full = {k: final_j[f"candidate {k}"] for k in names}
    failed = [r for r in info_best if r.get("failed")]
    if failed:
        raise TuneError(f"{name}: {len(failed)} of the {len(info_best)} runs of the best point failed, so its J "
                        f"({j_best * 1e3:.6g} mm) counts {FAIL_RMSE_M:g} m for each; the runner says: "
                        f"{failed[0]['error']}")
    full = dict(obj.base)
    full.update(sets)
    wall = time.perf_counter() - t0
    prog.tick([], f"done ({res['stop']})", force=True)
    out = {
        "controller": controller,
        "budget": budget,
        "budget_rule": (f"{budget_per_param} evaluations per tuned parameter, or stop when the best J improves by "
                        f"< {PLATEAU_REL:g} (relative) over 10 + ceil(30 d / population) CMA-ES generations"
                        if search == "cma" else
                        f"{budget_per_param} evaluations per tuned parameter at most; IPOP-CMA-ES restarts until "
                        f"{AGREE_RUNS} runs end within {AGREE_REL:g} (relative) of the best J, each run to its "
                        f"convergence test (TolFun {TOL_FUN_REL:g} relative, TolX {TOL_X:g}), then a Nelder-Mead "
                        f"polish with the rest (at least {POLISH_SHARE:g} of the budget)"),
        "search": search,
        "checks": checks,
        "abort_factor": abort_factor,
        "seed": seed,
        "evaluations": res["evaluations"] + len(names),
        "aborted_evaluations": stats["aborted"],
        "checked_evaluations": stats["checked"],
        "sil_runs": stats["runs"] + stats["final_runs"],
        "sil_steps": stats["steps"] + stats["final_steps"],
        "sil_steps_finalists": stats["final_steps"],
        "stop": res["stop"],
        "generations": res["generations"],
        "restarts": res.get("restarts", []),
        "polish_gain_rel": res.get("polish_gain_rel", 0.0),
        "finalists_j_m": final_j,
        "gate": gate.describe() if gate is not None else None,
        "gate_rejected": [{"finalist": k, "J_m": final_j[k], "reasons": verdicts[k]["reasons"]}
                          for k in order if k in verdicts and not verdicts[k]["passed"] and
                          final_j[k] <= final_j[pick]],
        "gate_verdicts": {k: v for k, v in verdicts.items()},
        "picked": pick,
        "candidates_j_m": cand_full,
        "best_origin": origin,
        "J_initial_file_m": cand_full["initial_file"],
        "J_initial_runs": [],
        "J_start_m": cand_full["hand_set_start"],
        "J_tuned_m": float(j_best),
        "J_search_m": min(res["best_j"], cand_j[best_name]),
        "J_tuned_runs": info_best,
        "J_tuned_parts": summarise_runs(info_best),
        "objective": obj.describe(),
        # the value of every parameter of the search space at the point written (whichever candidate won)
        "tuned": {dm.key: (full["sgp.delta_max"] / full["sgp.delta_min"] if dm.key == DELTA_RATIO else full[dm.key])
                  for dm in space},
        "written": sets,
        "space": [
            {"key": dm.key, "lo": dm.lo, "hi": dm.hi, "start": dm.x0, "scale": "log10" if dm.log else "linear",
             "off": dm.off}
            for dm in space
        ],
        "wall_s": wall,
        "best_j_per_generation_m": res["best_j_per_generation"],
    }
    if controller in ADAPTIVE and "adapt.kp_min" not in best:
        b = obj.assg_bounds(derive_sets(controller, best))
        out["gain_margin_db"] = b.gm0_db
        out["bound_factors"] = list(b.factors)
    return out


def convergence_check(controller: str, obj: "Objective", values: Mapping[str, float], budget: int,
                      map_fn: MapFn | None = None, plant_file: Path | None = None) -> dict:
    """The study's own check of convergence: a different optimiser (bounded Powell, scipy)
    polishes a tuned point (runner keys, e.g. a final file's) on the same objective (the full J,
    checks included) with ``budget`` evaluations; returns J before and after and the relative
    gain.  A converged tuning leaves it (almost) nothing to gain."""
    space = spaces_for(plant_file or obj.plant_file)[controller]
    mapper = map_fn or thread_map(1)
    full = dict(obj.base)
    full.update(values)
    u0 = to_space(space, full)

    def decode(u: np.ndarray) -> dict[str, float]:
        return {dm.key: dm.from_unit(x) for dm, x in zip(space, u)}

    def evaluate(us: list[np.ndarray]) -> list[float]:
        return [float(r[0]) for r in mapper(eval_candidate, [(obj, decode(u), True, None) for u in us])]

    j0 = evaluate([u0])[0]
    p = polish(evaluate, u0, j0, budget, method="Powell")
    gain = (j0 - p["best_j"]) / j0 if j0 > 0 and math.isfinite(j0) else 0.0
    return {"J_m": j0, "J_polished_m": p["best_j"], "gain_rel": max(gain, 0.0), "evaluations": p["evaluations"] + 1}


class TuneError(RuntimeError):
    """The tuning cannot give a file: no candidate ran, or the best point's runs failed."""


def _all_failed(info: Sequence[dict]) -> bool:
    """Whether every run of J (checks included) of one evaluation failed."""
    return bool(info) and all(r.get("failed") for r in info)


def _first_error(info: Sequence[dict]) -> str:
    for r in info:
        if r.get("failed"):
            return str(r.get("error", "no result"))
    return "no error"


def full_params(init_file: Path, result: dict) -> dict[str, float]:
    """The complete parameter set (runner keys) of a tuning result."""
    p = read_ini_flat(init_file)
    p.update(result["written"])
    return p


def write_params(controller: str, result: dict, init_file: Path, out_file: Path, when: str) -> None:
    text = init_file.read_text(encoding="utf-8")
    # the description (first comment line) without the old "Written by" sentence
    lines = text.splitlines()
    if lines and lines[0].lstrip().startswith(";"):
        lines[0] = clean_description(lines[0])
    text = "\n".join(lines) + "\n"
    header = [
        f"written by the tuner (python -m assg_tools.tune, make tune) on {when}",
        ("CMA-ES (cmaes)" if result.get("search", "cma") == "cma" else
         f"IPOP-CMA-ES (cmaes, {len(result.get('restarts', []))} runs) and a Nelder-Mead polish")
        + f", budget {result['budget']} evaluations of J, seed {result['seed']}, "
        f"{result['evaluations']} used (stop: {result['stop']}); best point from: {result['best_origin']}",
        *([f"acceptance gate (docs/sil.md): passed {len(result['gate']['runs'])} runs ("
           + ", ".join(result["gate"]["runs"]) + f"); finalists with a lower J turned away: "
           f"{len(result.get('gate_rejected', []))}"] if result.get("gate") else []),
        f"J = {result['J_tuned_m'] * 1e3:.6g} mm = mean of RMSE + w_hf * u_hf (+ fragility penalty) over "
        + ", ".join(result["objective"]["scenarios"]) + " on the plants "
        + ", ".join(p["name"] for p in result["objective"]["plants"])
        + f" (w_hf = {result['objective']['chatter_weight_m_per_rpm'] * 1e3:.4g} mm/rpm; docs/sil.md)",
        *[
            f"{name} plant: mean RMSE {v['rmse_m'] * 1e3:.4g} mm, mean u_hf {v['u_hf_rms_rpm']:.4g} rpm"
            + (f", largest RMSE change with half the sub-step {100 * v['substep_change_max']:.3g} %"
               if "substep_change_max" in v else "")
            + (f", fixed/float RMSE {v['fixed_rmse_ratio']:.4f}, fixed-build check penalty "
               f"{v['fixed_check_m'] * 1e3:g} mm" if "fixed_check_m" in v else "")
            for name, v in result["J_tuned_parts"].items()
        ],
        f"J of the initial file = {result['J_initial_file_m'] * 1e3:.6g} mm",
        "tuned keys: " + " ".join(result["tuned"]),
        "the other keys keep their hand-set values (docs/sil.md, Tuning)",
    ]
    if controller in ADAPTIVE and "gain_margin_db" in result:
        header.append(
            "[adapt] kp/ki/kd bounds: the 3 dB gain-margin rule (tune.joint_bounds: the three gains scaled "
            "together, the worst of the conditions' linear plants) at the tuned nominal gains, "
            f"GM0 = {result['gain_margin_db']:.2f} dB"
            + (" (below 3 dB or unstable: upper bounds = nominal)" if not result["gain_margin_db"] > 3.0 else "")
        )
    out_file.write_text(write_ini(text, result["written"], header), encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-tune", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/host/assg_sil")
    ap.add_argument("--budget", type=int, default=None,
                    help=f"evaluations of J per controller at most (default {BUDGET_PER_PARAM} per tuned parameter)")
    ap.add_argument("--budget-per-param", type=int, default=BUDGET_PER_PARAM)
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    ap.add_argument("--out", default="params", help="where ctl_<controller>.ini is written")
    ap.add_argument("--init", default=None, help="directory of the initial ctl_*.ini (default: --out)")
    ap.add_argument("--plant", default="params/eha_default.ini")
    ap.add_argument("--results", default="results", help="where tuning.json is written")
    ap.add_argument("--root", default=None)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    if args.budget is not None and args.budget < 2:
        ap.error("--budget must be at least 2")

    root = Path(args.root).resolve() if args.root else silrun.repo_root()

    def absp(p):
        q = Path(p)
        return q if q.is_absolute() else (Path.cwd() / q).resolve()

    binary, out_dir, results_dir = absp(args.bin), absp(args.out), absp(args.results)
    init_dir = absp(args.init) if args.init else out_dir
    plant = absp(args.plant)
    workers = args.workers or silrun.default_workers()
    out_dir.mkdir(parents=True, exist_ok=True)
    results_dir.mkdir(parents=True, exist_ok=True)
    tj = results_dir / "tuning.json"
    summary = {}
    if tj.is_file():
        try:
            summary = json.loads(tj.read_text(encoding="utf-8")).get("controllers", {})
        except (ValueError, AttributeError):
            summary = {}
    t0 = time.perf_counter()
    run_id = provenance.new_run_id()
    best_full: dict[str, dict[str, float]] = {}
    for c in [x for x in TUNE_ORDER if x in args.controllers]:
        init_file = init_dir / f"ctl_{c}.ini"
        # nested points of the simpler controllers: their best of this run, else their file in --out
        nested = {}
        for small in NESTS[c]:
            p_small = best_full.get(small)
            if p_small is None and (out_dir / f"ctl_{small}.ini").is_file():
                p_small = read_ini_flat(out_dir / f"ctl_{small}.ini")
            if p_small is not None:
                nested[f"nested_{small}"] = nested_point(small, c, p_small)
        try:
            res = tune_controller(
                c, binary=binary, root=root, init_file=init_file, plant_file=plant, budget=args.budget,
                seed=args.seed, workers=workers, candidates=nested, budget_per_param=args.budget_per_param,
                gate=Gate(binary, c, root, plant_file=plant),
            )
        except TuneError as exc:
            print(f"assg-tune: {exc}", file=sys.stderr)  # it names the controller
            return 1
        except (SilError, OSError, ValueError) as exc:
            print(f"assg-tune: {c}: {exc}", file=sys.stderr)
            return 1
        when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        out_file = out_dir / f"ctl_{c}.ini"
        # written beside the output, checked, and only then renamed into place: a file that does
        # not give the search's J never replaces the output
        tmp_file = out_dir / f".ctl_{c}.ini.{os.getpid()}.tmp"
        try:
            write_params(c, res, init_file, tmp_file, when)
            # check the written file: same J in the float build, and the fixed build's J
            obj = Objective(binary, c, tmp_file, root, plant_file=plant)
            j_file, _ = obj.evaluate_file(tmp_file, workers=workers)
            j_fixed, fixed_runs = obj.evaluate_file(tmp_file, fixed=True, workers=workers)
            if abs(j_file - res["J_tuned_m"]) > 1e-12 + 1e-9 * abs(j_file):
                print(f"assg-tune: {c}: the file the search would write gives J = {j_file} m, the search "
                      f"{res['J_tuned_m']} m; {out_file} is left as it was", file=sys.stderr)
                return 1
            os.replace(tmp_file, out_file)
        finally:
            with contextlib.suppress(OSError):
                tmp_file.unlink()
        best_full[c] = read_ini_flat(out_file)
        res["J_written_file_m"] = j_file
        res["J_fixed_m"] = j_fixed
        res["fixed_runs"] = fixed_runs
        res["J_fixed_parts"] = summarise_runs(fixed_runs)
        res["written_at"] = when
        # what the file comes from: this run, and the hash of every input that decided it
        inputs = dict(provenance.code_files(root, binary), init=init_file, plant=plant)
        inputs.update({f"scenario:{sc}": root / sc for sc in (*TUNE_SCENARIOS, *GATE_SCENARIOS)})
        res["run_id"] = run_id
        res["inputs_sha256"] = provenance.inputs_hash(inputs, {"seed": args.seed, "budget": args.budget,
                                                              "per_param": args.budget_per_param, "nested": nested})
        print(
            f"[{c}] J {res['J_initial_file_m'] * 1e3:.4f} mm -> {res['J_tuned_m'] * 1e3:.4f} mm "
            f"(file check {j_file * 1e3:.4f} mm, fixed build {j_fixed * 1e3:.4f} mm), "
            f"{res['evaluations']} evaluations, {res['wall_s']:.0f} s; wrote {out_file}"
        )
        summary[c] = res
        tj.write_text(
            json.dumps({"procedure": "docs/sil.md#tuning", "objective": obj.describe(), "controllers": summary},
                       indent=2, default=float) + "\n",
            encoding="utf-8",
        )
    print(f"tuning: done in {time.perf_counter() - t0:.0f} s; wrote {tj}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
