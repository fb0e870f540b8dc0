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

Search space: every gain-like parameter of the controller (SPACES below), in log10
space for strictly positive parameters (DECADES = 3 decades either side of the
hand-set start value, cut to the ctl_params.h ranges), linear for d_ref_weight in
[0, 1] and for k_sg (either sign) in [-20, 20].  Every other key keeps the value of
the initial file.  For ASSG the [adapt] gain bounds are computed for each candidate
from its nominal gains with the 3 dB gain-margin rule (linear.adaptation_bounds) and
passed along with the candidate.

Optimiser, with the same budget B of evaluations of J for every controller:
 1. exploration: the hand-set start and B*EXPLORE_FRACTION - 1 points of a scrambled
    Latin hypercube (scipy.stats.qmc, seeded) in the unit cube of the search space,
    evaluated over 2 processes;
 2. refinement: NM_LANES Nelder-Mead lanes (scipy.optimize.minimize, bounds [0, 1],
    adaptive coefficients, initial simplex NM_STEP of each interval), one from each
    of the NM_LANES best distinct exploration points, each with an equal share of
    the remaining budget, 2 lanes at a time; a lane that converges restarts from its
    best point with half the simplex size (back to NM_STEP below NM_STEP/8) until its
    share is spent.
The best point of all is written.  Every step is deterministic (seeded exploration,
deterministic runner), so the result is reproducible.
"""

from __future__ import annotations

import argparse
import atexit
import configparser
import datetime as _dt
import json
import math
import re
import shutil
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from . import linear, silrun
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
EXPLORE_FRACTION = 0.2  # share of the budget for the exploration stage
NM_LANES = 4            # Nelder-Mead lanes of the refinement stage
NM_STEP = 0.1           # initial simplex: this fraction of each search interval
DEFAULT_BUDGET = 2000
DEFAULT_SEED = 1
SIG_DIGITS = 6         # candidates are rounded to this many significant digits before they run


@dataclass(frozen=True)
class Dim:
    """One tuned parameter: INI key, bounds, hand-set start, scale."""

    key: str
    lo: float
    hi: float
    x0: float
    log: bool = True
    why: str = ""

    def to_unit(self, x: float) -> float:
        if self.log:
            return (math.log10(x) - math.log10(self.lo)) / (math.log10(self.hi) - math.log10(self.lo))
        return (x - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            x = 10.0 ** (math.log10(self.lo) + u * (math.log10(self.hi) - math.log10(self.lo)))
        else:
            x = self.lo + u * (self.hi - self.lo)
        return round_sig(min(max(x, self.lo), self.hi), SIG_DIGITS)


def round_sig(x: float, digits: int = SIG_DIGITS) -> float:
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits}g}")


#: half-width of the log10 search interval around the hand-set value [decades]
DECADES = 3.0


def decade(key: str, x0: float, lo_limit: float | None = None, hi_limit: float | None = None, why: str = "") -> Dim:
    """log10 space, DECADES either side of x0, cut to the ctl_params.h range."""
    lo, hi = x0 / 10.0**DECADES, x0 * 10.0**DECADES
    if lo_limit is not None:
        lo = max(lo, lo_limit)
    if hi_limit is not None:
        hi = min(hi, hi_limit)
    return Dim(key, lo, hi, x0, True, why)


# The hand-set start values are those of the initial parameter files (params/ctl_*.ini
# as first written by hand); they are constants here so that the search space does
# not move when the tuner overwrites those files.
_PID_CORE = (
    decade("pid.kp", 6.0),
    decade("pid.ki", 10.0),
    decade("pid.kd", 0.05),
    decade("loop.d_tau_s", 0.003),
    Dim("loop.d_ref_weight", 0.0, 1.0, 1.0, False),
)
_FPID_EXTRA = (
    decade("fpid.e_scale_mm", 2.0),
    decade("fpid.de_scale_mm_s", 50.0),
    decade("fpid.dkp_max", 2.0),
    decade("fpid.dki_max", 3.0),
    decade("fpid.dkd_max", 0.02),
)
_SMC_EXTRA = (
    decade("smc.c1", 20.0),
    decade("smc.c0", 100.0),
    decade("smc.k_max_rpm", 5.0),
    decade("smc.beta", 10.0),
)
# ASSG: its SMCPID part exactly like SMCPID, plus this subset of the adaptation and
# predictor parameters (docs/sil.md says why these and not the others).
_ASSG_EXTRA = (
    decade("adapt.eta_p", 1e-5, why="eq. 21 rate of kp"),
    decade("adapt.eta_i", 1e-5, why="eq. 21 rate of ki"),
    # 4e-9: the smallest decade-side value the fixed build represents (Q4.27 LSB 7.5e-9 / 2)
    decade("adapt.eta_d", 1e-8, lo_limit=4e-9, why="eq. 21 rate of kd"),
    decade("adapt.s_dead", 0.5, why="dead zone on S: the noise floor of the adaptation"),
    Dim("sgp.k_sg", -20.0, 20.0, -2.0, False, why="eq. 41 compensation gain, either sign"),
    # delta_max > delta_init = 2 is required by the runner's [sgp] checks
    decade("sgp.delta_max", 5.0, lo_limit=2.5, why="largest prediction step of the APS"),
    decade("sgp.gm1_level_mm", 100.0, why="GM1 shift level: how much the prediction bends"),
)

_SPACES_UNCUT: dict[str, tuple[Dim, ...]] = {
    "pid": _PID_CORE,
    "fpid": _PID_CORE + _FPID_EXTRA,
    "smcpid": _PID_CORE + _SMC_EXTRA,
    "assg": _PID_CORE + _SMC_EXTRA + _ASSG_EXTRA,
}


CTL_PARAMS_H = "host_sim/sil/ctl_params.h"


def ctl_param_ranges(root: Path | None = None) -> dict[str, tuple[float, float]]:
    """The [lo, hi] range of every controller parameter, read from the X-macro table of
    host_sim/sil/ctl_params.h (the runner rejects values outside them)."""
    path = (root or silrun.repo_root()) / CTL_PARAMS_H
    text = path.read_text(encoding="utf-8")
    pat = re.compile(r'X\(\s*\w+\s*,\s*"(\w+)"\s*,\s*"(\w+)"\s*,\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)\s*,')
    out = {f"{m.group(1)}.{m.group(2)}": (float(m.group(3)), float(m.group(4))) for m in pat.finditer(text)}
    if not out:
        raise ValueError(f"{path}: no parameter table found")
    return out


def cut_to_ranges(space: Sequence[Dim], ranges: Mapping[str, tuple[float, float]]) -> tuple[Dim, ...]:
    """Each interval cut to the parameter's ctl_params.h range (log10 intervals also
    stay above 0)."""
    out = []
    for d in space:
        lo, hi = ranges[d.key]
        nlo, nhi = max(d.lo, lo), min(d.hi, hi)
        if d.log and nlo <= 0.0:
            nlo = d.lo
        if not nlo < nhi or not nlo <= d.x0 <= nhi:
            raise ValueError(f"{d.key}: search interval [{nlo}, {nhi}] is empty or misses the start {d.x0}")
        out.append(Dim(d.key, nlo, nhi, d.x0, d.log, d.why))
    return tuple(out)


_RANGES = ctl_param_ranges()
SPACES: dict[str, tuple[Dim, ...]] = {c: cut_to_ranges(v, _RANGES) for c, v in _SPACES_UNCUT.items()}


# ------------------------------------------------------------------- INI helpers
def read_ini_flat(path: str | Path) -> dict[str, float]:
    """A ctl_*.ini file as {'section.key': value}."""
    cp = configparser.ConfigParser(comment_prefixes=(";", "#"), inline_comment_prefixes=None)
    cp.optionxform = str
    with open(path, encoding="utf-8") as f:
        cp.read_file(f)
    return {f"{s}.{k}": float(v) for s in cp.sections() for k, v in cp.items(s)}


_TUNER_MARK = "; tune:"
INI_LINE_MAX = 100  # libinih reads lines of up to 200 characters: keep well below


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


def scenario_on_plant(scenario: Path, plant: TunePlant) -> Path:
    """The scenario file itself for the nominal plant, else a copy with a [plant] section."""
    if not plant.overrides:
        return scenario
    text = scenario.read_text(encoding="utf-8")
    if re.search(r"^\s*\[plant\]", text, re.M):
        raise ValueError(f"{scenario}: a tuning scenario may not have its own [plant] section")
    lines = [f"{k} = {silrun.format_value(v)}" for k, v in plant.overrides.items()]
    out = _derived_dir() / f"{scenario.stem}@{plant.name}.ini"
    out.write_text(text.rstrip("\n") + f"\n\n; tuning plant '{plant.name}': {plant.why}\n[plant]\n"
                   + "\n".join(lines) + "\n", encoding="utf-8")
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
    cp = configparser.ConfigParser(inline_comment_prefixes=None, comment_prefixes=("#", ";"))
    with open(plant_file, encoding="utf-8") as f:
        cp.read_file(f)
    return float(cp.get("solver", "substep_max_s"))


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
    ):
        self.binary = binary
        self.controller = controller
        self.params_file = params_file
        self.root = root
        self.plant_file = Path(plant_file) if plant_file is not None else root / DEFAULT_PLANT
        phys = linear.read_plant_physics(self.plant_file)
        self.plants = tune_plants(phys)
        self.chatter_weight = chatter_weight_m_per_rpm(phys)
        self.half_substep_s = plant_substep_s(self.plant_file) / 2.0
        half = TunePlant("nominal-half-substep", {"solver.substep_max_s": self.half_substep_s},
                         "the nominal plant integrated with half the sub-step (fragility check)")
        # every scenario on every plant (plants outer), then the checks of the nominal runs
        self.runs: list[RunSpec] = [RunSpec(scenario_on_plant(root / sc, p), p.name)
                                    for p in self.plants for sc in scenarios]
        self.runs += [RunSpec(scenario_on_plant(root / sc, half), half.name, check_of=i, check="substep")
                      for i, sc in enumerate(scenarios)]
        # the first scenario on the nominal plant in the fixed-point build
        self.runs.append(RunSpec(self.runs[0].scenario, "nominal-fixed-build", check_of=0, check="fixed", fixed=True))
        self.plant_lin = plant_lin
        self.base = read_ini_flat(params_file)

    def describe(self) -> dict:
        """The objective, for results/tuning.json."""
        return {
            "formula": "J = mean over the scenario x plant runs of rmse_m + chatter_weight_m_per_rpm * "
                       "u_hf_rms_rpm + fragility penalty "
                       f"(+ {PENALTY_FLAG_M:g} m per run with step errors, + {PENALTY_FLAG_M:g} m per run with "
                       f"saturations; a failed run costs {FAIL_RMSE_M:g} m)",
            "scenarios": list(TUNE_SCENARIOS),
            "plants": [{"name": p.name, "overrides": dict(p.overrides), "why": p.why} for p in self.plants],
            "chatter_weight_m_per_rpm": self.chatter_weight,
            "chatter": "u_hf_rms_rpm: RMS of the command after a 2nd-order Butterworth high-pass at "
                       "1/(2 pi tau_m) (the runner's JSON line)",
            "fragility": f"each nominal-plant run again with solver.substep_max_s = {self.half_substep_s:g} s; "
                         f"d = |RMSE(half) / RMSE - 1|; the run's cost grows by "
                         f"{FRAGILITY_SLOPE:g} * RMSE * max(0, d - {FRAGILITY_MAX:g})",
            "fixed_build_check": f"{TUNE_SCENARIOS[0]} on the nominal plant again in the fixed-point build: "
                                 f"+ {PENALTY_FLAG_M:g} m for saturations, + {PENALTY_FLAG_M:g} m for step "
                                 f"errors, + {PENALTY_FLAG_M:g} m if its RMSE is more than "
                                 f"{100 * FIXED_RMSE_TOL:g} % away from the float build's",
        }

    def sets_for(self, cand: Mapping[str, float]) -> dict[str, float]:
        """The --set options of a candidate (with ASSG's gain-margin bounds)."""
        sets = dict(cand)
        if self.controller == "assg":
            sets.update(self.assg_bounds(cand).as_sets())
        return sets

    def assg_bounds(self, cand: Mapping[str, float]) -> linear.GainBounds:
        p = dict(self.base)
        p.update(cand)
        ctrl = linear.ctrl_from_params(p, with_smc=True)
        return linear.adaptation_bounds(self.plant_lin, ctrl)

    def jobs(self, sets: Mapping[str, float], fixed: bool = False, params_file: Path | None = None) -> list[SilJob]:
        return [
            SilJob(scenario=r.scenario, controller=self.controller, fixed=fixed or r.fixed,
                   params=params_file or self.params_file, plant=self.plant_file, sets=sets, tag=r.plant)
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
                             "error": str(r).splitlines()[0] if r is not None else "no result"})
                if spec.check_of < 0:
                    cost[i] = FAIL_RMSE_M
                continue
            row = {k: r[k] for k in ("scenario", "rmse_m", "saturations", "step_errors")}
            row["plant"] = spec.plant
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

    def _combine(self, res: Sequence[dict | SilError]) -> tuple[float, list[dict]]:
        return self.combine(res, self.runs, self.chatter_weight)

    def evaluate(self, cand: Mapping[str, float], workers: int = 1, fixed: bool = False) -> tuple[float, list[dict]]:
        sets = self.sets_for(cand)
        res = silrun.run_many(self.binary, self.jobs(sets, fixed), workers=workers, root=self.root, raise_errors=False)
        return self._combine(res)

    def evaluate_file(self, params_file: Path, fixed: bool = False, workers: int = 2) -> tuple[float, list[dict]]:
        res = silrun.run_many(
            self.binary, self.jobs({}, fixed, params_file), workers=workers, root=self.root, raise_errors=False
        )
        return self._combine(res)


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


# --------------------------------------------------------------------- optimiser
class Progress:
    def __init__(self, name: str, budget: int, log: Callable[[str], None] = print, every_s: float = 5.0):
        self.name, self.budget, self.log, self.every_s = name, budget, log, every_s
        self.done = 0
        self.best = math.inf
        self.t0 = time.perf_counter()
        self.t_last = -math.inf
        self.lock = threading.Lock()

    def tick(self, j: float, stage: str) -> None:
        with self.lock:
            self.done += 1
            self.best = min(self.best, j)
            now = time.perf_counter()
            if now - self.t_last >= self.every_s or self.done == self.budget:
                self.t_last = now
                el = now - self.t0
                eta = el / self.done * (self.budget - self.done)
                self.log(
                    f"  [{self.name}] {stage:7s} {self.done:4d}/{self.budget} evaluations, "
                    f"best J {self.best * 1e3:.4f} mm, {el:5.0f} s elapsed, ETA {eta:4.0f} s"
                )


class _BudgetSpent(Exception):
    pass


@dataclass
class Lane:
    """One Nelder-Mead lane with its own budget and cache (deterministic)."""

    f: Callable[[np.ndarray], float]
    budget: int
    used: int = 0

    def __post_init__(self):
        self.cache: dict[tuple, float] = {}
        self.best_u: np.ndarray | None = None
        self.best_j = math.inf

    def __call__(self, u: np.ndarray) -> float:
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        key = tuple(np.round(u, 9))
        if key in self.cache:
            return self.cache[key]
        if self.used >= self.budget:
            raise _BudgetSpent
        self.used += 1
        j = self.f(u)
        self.cache[key] = j
        if j < self.best_j:
            self.best_j, self.best_u = j, u.copy()
        return j

    def run(self, u0: np.ndarray, j0: float, step: float = NM_STEP, min_step: float = NM_STEP / 8) -> None:
        from scipy.optimize import minimize

        self.cache[tuple(np.round(u0, 9))] = j0
        self.best_u, self.best_j = u0.copy(), j0
        d = len(u0)
        while self.used < self.budget:
            if step < min_step:
                step = NM_STEP  # start over with a large simplex: the share is always spent
            start = self.best_u.copy()
            simplex = [start]
            for i in range(d):
                v = start.copy()
                v[i] = v[i] + step if v[i] + step <= 1.0 else v[i] - step
                simplex.append(v)
            try:
                minimize(
                    self,
                    start,
                    method="Nelder-Mead",
                    bounds=[(0.0, 1.0)] * d,
                    options={
                        "initial_simplex": np.array(simplex),
                        "maxfev": 10**9,
                        "xatol": 1e-3,
                        "fatol": 1e-8,
                        "adaptive": True,
                    },
                )
            except _BudgetSpent:
                break
            step /= 2.0


def optimise(
    f_unit: Callable[[np.ndarray], float],
    d: int,
    u_start: np.ndarray,
    budget: int,
    seed: int,
    workers: int,
    progress: Progress | None = None,
) -> dict:
    """Exploration (start + Latin hypercube), then NM_LANES Nelder-Mead lanes from the
    best distinct exploration points, run over ``workers`` threads (each lane runs its
    candidates one after the other, so at most ``workers`` runner processes run)."""
    from scipy.stats import qmc

    n_explore = max(2, int(round(budget * EXPLORE_FRACTION)))
    n_explore = min(n_explore, budget)
    lhs = qmc.LatinHypercube(d=d, scramble=True, seed=seed).random(n_explore - 1)
    pts = [np.asarray(u_start, dtype=float)] + [np.asarray(p) for p in lhs]

    def f_tick(u, stage):
        j = f_unit(u)
        if progress:
            progress.tick(j, stage)
        return j

    with ThreadPoolExecutor(max_workers=workers) as pool:
        js = list(pool.map(lambda u: f_tick(u, "explore"), pts))
    order = np.argsort(js, kind="stable")
    history = {"explore_j": [float(j) for j in js]}
    remaining = budget - n_explore
    # lanes: from the NM_LANES best distinct exploration points, while each gets at
    # least 2 (d + 1) evaluations
    n_lanes = max(0, min(NM_LANES, remaining // (2 * (d + 1)))) or (1 if remaining > 0 else 0)
    starts: list[int] = []
    for k in order:
        if len(starts) >= n_lanes:
            break
        if all(np.max(np.abs(pts[k] - pts[j])) > 1e-6 for j in starts):
            starts.append(int(k))
    per = [remaining // len(starts) + (1 if i < remaining % len(starts) else 0) for i in range(len(starts))] if starts else []
    lanes = [Lane(lambda u: f_tick(u, "refine"), per[i]) for i in range(len(starts))]
    if lanes:
        with ThreadPoolExecutor(max_workers=min(workers, len(lanes))) as pool:
            futs = [pool.submit(lanes[i].run, pts[k], js[k]) for i, k in enumerate(starts)]
            for fu in futs:
                fu.result()
    cands = [(js[order[0]], pts[order[0]])] + [(ln.best_j, ln.best_u) for ln in lanes if ln.best_u is not None]
    best_j, best_u = min(cands, key=lambda x: x[0])
    history["lane_used"] = [ln.used for ln in lanes]
    history["lane_best_j"] = [ln.best_j for ln in lanes]
    return {
        "best_u": best_u,
        "best_j": float(best_j),
        "evaluations": n_explore + sum(ln.used for ln in lanes),
        "history": history,
    }


# ------------------------------------------------------------------ one controller
def tune_controller(
    controller: str,
    *,
    binary: Path,
    root: Path,
    init_file: Path,
    plant_file: Path,
    budget: int,
    seed: int,
    workers: int = 2,
    log: Callable[[str], None] = print,
) -> dict:
    space = SPACES[controller]
    plant_lin = linear.plant_from_ini(plant_file, delay_s=1e-3) if controller == "assg" else None
    obj = Objective(binary, controller, init_file, root, plant_lin=plant_lin, plant_file=plant_file)
    t0 = time.perf_counter()

    def decode(u: np.ndarray) -> dict[str, float]:
        return {dm.key: dm.from_unit(x) for dm, x in zip(space, u)}

    def f_unit(u: np.ndarray) -> float:
        j, _ = obj.evaluate(decode(u), workers=1)
        return j

    j_init, info_init = obj.evaluate_file(init_file, workers=workers)
    start = {dm.key: dm.x0 for dm in space}
    u_start = np.array([dm.to_unit(dm.x0) for dm in space])
    differs = {k: (obj.base.get(k), v) for k, v in start.items() if obj.base.get(k) != v}
    log(
        f"[{controller}] {len(space)} parameters, budget {budget}, seed {seed}; "
        f"initial file J = {j_init * 1e3:.4f} mm"
        + (f" (it differs from the hand-set start in {', '.join(differs)})" if differs else "")
    )
    prog = Progress(controller, budget, log)
    res = optimise(f_unit, len(space), u_start, budget, seed, workers, prog)
    best = decode(res["best_u"])
    sets = obj.sets_for(best)
    _, info_best = obj.evaluate(best, workers=workers)  # what went into the best J, per run
    wall = time.perf_counter() - t0
    out = {
        "controller": controller,
        "budget": budget,
        "seed": seed,
        "evaluations": res["evaluations"],
        "J_initial_file_m": j_init,
        "J_initial_runs": info_init,
        "J_start_m": res["history"]["explore_j"][0],
        "J_tuned_m": res["best_j"],
        "J_tuned_runs": info_best,
        "J_tuned_parts": summarise_runs(info_best),
        "objective": obj.describe(),
        "tuned": {k: best[k] for k in best},
        "written": sets,
        "space": [
            {"key": dm.key, "lo": dm.lo, "hi": dm.hi, "start": dm.x0, "scale": "log10" if dm.log else "linear"}
            for dm in space
        ],
        "wall_s": wall,
        "lanes": {"used": res["history"]["lane_used"], "best_j_m": res["history"]["lane_best_j"]},
    }
    if controller == "assg":
        b = obj.assg_bounds(best)
        out["gain_margin_db"] = b.gm0_db
        out["bound_factors"] = list(b.factors)
    return out


def write_params(controller: str, result: dict, init_file: Path, out_file: Path, when: str) -> None:
    text = init_file.read_text(encoding="utf-8")
    # the description (first comment line) without the old "Written by" sentence
    lines = text.splitlines()
    if lines and lines[0].lstrip().startswith(";"):
        lines[0] = clean_description(lines[0])
    text = "\n".join(lines) + "\n"
    header = [
        f"written by the tuner (python -m assg_tools.tune, make tune) on {when}",
        f"budget {result['budget']} evaluations of J, seed {result['seed']}, {result['evaluations']} used",
        f"J = {result['J_tuned_m'] * 1e3:.6g} mm = mean of RMSE + w_hf * u_hf (+ fragility penalty) over "
        + ", ".join(TUNE_SCENARIOS) + " on the plants "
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
    if controller == "assg":
        header.append(
            "[adapt] kp/ki/kd bounds: the 3 dB gain-margin rule (tools/assg_tools/linear.py) at the tuned "
            f"nominal gains, GM0 = {result['gain_margin_db']:.2f} dB"
            + (" (below 3 dB or unstable: upper bounds = nominal)" if not result["gain_margin_db"] > 3.0 else "")
        )
    out_file.write_text(write_ini(text, result["written"], header), encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-tune", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/host/assg_sil")
    ap.add_argument("--budget", type=int, default=DEFAULT_BUDGET, help="evaluations of J per controller")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    ap.add_argument("--out", default="params", help="where ctl_<controller>.ini is written")
    ap.add_argument("--init", default=None, help="directory of the initial ctl_*.ini (default: --out)")
    ap.add_argument("--plant", default="params/eha_default.ini")
    ap.add_argument("--results", default="results", help="where tuning.json is written")
    ap.add_argument("--root", default=None)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    if args.budget < 2:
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
    for c in args.controllers:
        init_file = init_dir / f"ctl_{c}.ini"
        try:
            res = tune_controller(
                c, binary=binary, root=root, init_file=init_file, plant_file=plant, budget=args.budget,
                seed=args.seed, workers=workers,
            )
        except (SilError, OSError, ValueError) as exc:
            print(f"assg-tune: {c}: {exc}", file=sys.stderr)
            return 1
        when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        out_file = out_dir / f"ctl_{c}.ini"
        write_params(c, res, init_file, out_file, when)
        # check the written file: same J in the float build, and the fixed build's J
        obj = Objective(binary, c, out_file, root, plant_file=plant)
        j_file, _ = obj.evaluate_file(out_file, workers=workers)
        j_fixed, fixed_runs = obj.evaluate_file(out_file, fixed=True, workers=workers)
        res["J_written_file_m"] = j_file
        res["J_fixed_m"] = j_fixed
        res["fixed_runs"] = fixed_runs
        res["J_fixed_parts"] = summarise_runs(fixed_runs)
        res["written_at"] = when
        print(
            f"[{c}] J {res['J_initial_file_m'] * 1e3:.4f} mm -> {res['J_tuned_m'] * 1e3:.4f} mm "
            f"(file check {j_file * 1e3:.4f} mm, fixed build {j_fixed * 1e3:.4f} mm), "
            f"{res['evaluations']} evaluations, {res['wall_s']:.0f} s; wrote {out_file}"
        )
        mismatch = abs(j_file - res["J_tuned_m"]) > 1e-12 + 1e-9 * abs(j_file)
        summary[c] = res
        tj.write_text(
            json.dumps({"procedure": "docs/sil.md#tuning", "objective": obj.describe(), "controllers": summary},
                       indent=2, default=float) + "\n",
            encoding="utf-8",
        )
        if mismatch:
            print(f"assg-tune: {c}: the written file gives J = {j_file} m, the search {res['J_tuned_m']} m",
                  file=sys.stderr)
            return 1
    print(f"tuning: done in {time.perf_counter() - t0:.0f} s; wrote {tj}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
