"""assg-ident: identify the plant of a logged run (docs/identification.md).

  assg-ident run.blf --out params/my_plant.ini          fit, write the plant file and the report
  assg-ident run.csv --out my.ini --prior params/eha_default.ini --validate 0.3 --node 2

The log (.blf, .asc, python-can's .csv, .log, .trc; .mf4 with asammdf installed; or the decoded CSV of
``assg-log --decoded``) is decoded with the DBC (cantools): TelemetryFast (Position, MotorCmd) and Pressures
(HeadSide, RodSide; LoadForce, the load input of the replay) are required.  The samples are put on the grid of the
control period (``--period-ms``, default 1 ms; each message's frames on the ticks they were sent in), the command
held between its samples.  The fit replays the logged motor command through the C plant (``assg_sil --replay
--batch``, one process for the whole fit: host_sim/sil/sil_replay.h) and minimises the error of the replayed
position (delayed by the sensor delay) and pressures against the logged ones with scipy's ``least_squares``
(trust-region reflective, bounds from physics, the plant parameters in log scale, the delay in ms) on the first
part of the log; the rest (``--validate``, default the last 30 %) is the validation segment, replayed with the
estimate from the start of the log but never fitted on.

Identifiability (on the weighted residuals, each channel scaled by its own residual RMS, with the Jacobian at
the optimum): a parameter whose information alone leaves it a relative standard error above
``MAX_MARGINAL_REL`` has low sensitivity; one correlated above ``MAX_CORRELATION`` with another fitted one (the
weaker of the two) or with a joint standard error above ``MAX_JOINT_REL`` is not determined either.  Such a
parameter keeps the prior value, is fitted no more, and the report says why; the others are refitted.

Bad data is refused with exit status 2 and what is missing: no TelemetryFast position or command or no
Pressures of the node,
fewer than ``MIN_DURATION_S`` of samples, the command at the motor's speed limit or the piston at an end stop
for more than ``MAX_SATURATED_SHARE`` of the samples, or an experiment that does not excite the plant: the
Fisher information of a core parameter (mass, viscous friction, motor time constant), evaluated at the prior
with each channel's noise taken as 1 % of its spread (``precheck``), below ``MIN_INFORMATION``.

Exit status: 0 done; 1 the replay or the fit failed; 2 usage or bad input (errors are one line on stderr).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from . import ini_text
from .can import busopt
from .can import dbc as _dbc
from .can.decode import is_decoded_csv, iter_log_signals, read_decoded_csv

PROG = "assg-ident"

#: (message, signal) -> name of the series
SIGNALS = {
    ("TelemetryFast", "Position"): "pos_mm",
    ("TelemetryFast", "MotorCmd"): "u_rpm",
    ("Pressures", "HeadSide"): "p_h_bar",
    ("Pressures", "RodSide"): "p_r_bar",
    ("Pressures", "LoadForce"): "load_n",
}
#: the resolution of each signal in the DBC (its quantisation: the best-case noise is LSB / sqrt(12))
LSB = {"pos_mm": 0.01, "u_rpm": 0.1, "p_h_bar": 0.01, "p_r_bar": 0.01, "load_n": 0.1}

MIN_DURATION_S = 5.0        # a log shorter than this is refused
MAX_SATURATED_SHARE = 0.05  # of the samples with the command at the speed limit or the piston at a stop
SATURATION_FRACTION = 0.98  # |u| >= this x the speed limit counts as saturated
ENDSTOP_MARGIN_M = 0.5e-3   # the piston within this of 0 or the stroke counts as at a stop
MIN_INFORMATION = 1.0e8     # Fisher information of ln(core parameter) before the fit (precheck)
MAX_MARGINAL_REL = 0.05     # relative standard error of a parameter from its own information alone
MAX_JOINT_REL = 0.05        # relative standard error from the joint covariance
MAX_CORRELATION = 0.95
MIN_MOTION_MM = 0.5         # a log whose position moves less than this (peak to peak) is refused
FD_STEP = 1e-2              # forward-difference step of the Jacobian, in ln(parameter) (1 %: well above the
#                             jitter of the plant's error-controlled sub-steps)
FD_STEP_DELAY_MS = 0.05
#: central-difference step of the Jacobian the identifiability is judged on (5 %: the pump and the internal
#: leakage, which the plant sees only as their sum, show a column similarity of 0.9999 there, 0.999 at 1 %)
CD_STEP = 5e-2
MAX_ROUNDS = 4


class BadInput(Exception):
    """A log or an option the tool refuses (exit status 2)."""


class FitError(Exception):
    """The replay or the fit failed (exit status 1)."""


@dataclass(frozen=True)
class Param:
    """One identifiable parameter: its plant-file key (None: the sensor delay, not a plant-file key), its
    physical bounds [lo, hi] in the file's unit, the start when the prior is 0 and whether a log that cannot
    determine it is refused (core)."""

    name: str
    key: str | None
    unit: str
    lo: float
    hi: float
    start_if_zero: float = 0.0
    core: bool = False


LEAK_PUMP = "pump.leakage_m3_per_s_per_pa"
LEAK_INTERNAL = "cylinder.internal_leakage_m3_per_s_per_pa"
LEAK_TOTAL = "leakage.total"  # not a plant-file key: LEAK_PUMP + LEAK_INTERNAL, split at the prior's ratio

PARAMS = (
    Param("bulk modulus", "fluid.bulk_modulus_pa", "Pa", 1e8, 3e9),
    Param("moving mass", "mechanics.mass_kg", "kg", 0.2, 5000.0, core=True),
    Param("viscous friction", "mechanics.viscous_friction_n_per_m_per_s", "N/(m/s)", 1.0, 1e6, core=True),
    Param("Coulomb friction", "mechanics.coulomb_friction_n", "N", 0.5, 2e4, start_if_zero=20.0),
    Param("motor time constant", "motor.time_constant_s", "s", 2e-4, 0.5, core=True),
    # the pump's and the cylinder's internal leakage both flow from head to rod with the pressure difference
    # (host_sim/src/eha_plant.c, eq. 2-4): the plant sees only their sum, which is the parameter here
    Param("leakage (pump + internal)", LEAK_TOTAL, "m3/(s Pa)", 1e-15, 2e-9, start_if_zero=1e-12),
    Param("sensor delay", None, "s", 0.0, 0.05),
)
DELAY = PARAMS[-1]
LEAK_NAME = next(p.name for p in PARAMS if p.key == LEAK_TOTAL)
STRIBECK_KEY = "mechanics.stribeck_friction_n"


# --------------------------------------------------------------------------------------------------------------
# the log


@dataclass
class Log:
    """The log on the control period's grid: t [s from the first sample], the command, the measured position and
    (None without Pressures frames) pressures and load."""

    source: str
    node: int
    dt: float
    t: np.ndarray
    u_rpm: np.ndarray
    pos_m: np.ndarray
    p_h_bar: np.ndarray | None
    p_r_bar: np.ndarray | None
    load_n: np.ndarray | None
    frames: dict[str, int] = field(default_factory=dict)
    periods_ms: dict[str, float] = field(default_factory=dict)
    gaps: int = 0


def _mf4_available() -> bool:
    try:
        import asammdf  # noqa: F401
    except ImportError:
        return False
    return True


def read_series(path: str, node: int, dbc: str | None = None) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]],
                                                                       dict[int, int]]:
    """The series of SIGNALS of ``node`` as {name: (timestamps, values)} and the TelemetryFast frames of every
    node in the log ({node: count})."""
    raw: dict[str, tuple[list[float], list[float]]] = {n: ([], []) for n in SIGNALS.values()}
    by_node: dict[int, int] = {}

    def take(msg: str, nd: int, ts: float, sig: dict) -> None:
        if msg == "TelemetryFast":
            by_node[nd] = by_node.get(nd, 0) + 1
        if nd != node:
            return
        for (m, s), name in SIGNALS.items():
            if m == msg and s in sig and sig[s] is not None:
                raw[name][0].append(ts)
                raw[name][1].append(float(sig[s]))

    wanted = {m for m, _ in SIGNALS}
    if path.lower().endswith(".csv") and is_decoded_csv(path):
        for row in read_decoded_csv(path):
            msg = row.get("message", "")
            if msg in wanted and row.get("node", "").isdigit():
                sig = {s: row[f"{m}.{s}"] for (m, s) in SIGNALS if m == msg and row.get(f"{m}.{s}", "") != ""}
                take(msg, int(row["node"]), float(row["time"]), sig)
    else:
        if path.lower().endswith((".mf4", ".mdf")) and not _mf4_available():
            raise BadInput(f"{path}: reading MF4 needs the asammdf package (pip install asammdf), which is not "
                           "installed; or convert the log to BLF/ASC")
        for name, nd, ts, sig in iter_log_signals(path, _dbc.load_db(dbc), wanted):
            take(name, nd, ts, sig)
    out = {n: (np.asarray(ts, float), np.asarray(v, float)) for n, (ts, v) in raw.items()}
    return out, by_node


def _ticks(ts: np.ndarray, t0: float, dt: float) -> np.ndarray:
    """The control tick of each frame: the timestamps less the message's typical latency within a period (the
    circular median of their phase against the grid), rounded."""
    ph = (ts - t0) / dt
    frac = ph - np.round(ph)
    off = float(np.angle(np.mean(np.exp(2j * np.pi * frac))) / (2 * np.pi))
    return np.round(ph - off).astype(np.int64)


def resample(series: dict[str, tuple[np.ndarray, np.ndarray]], dt: float, source: str, node: int) -> Log:
    """The series on the grid of the control period, from the first to the last TelemetryFast tick: the command
    held (zero-order) from each of its samples, the position and pressures linear between theirs."""
    tf_t, pos = series["pos_mm"]
    _, u = series["u_rpm"]
    t0 = float(tf_t[0])
    k_tf = _ticks(tf_t, t0, dt)
    k_tf -= k_tf[0]
    keep = np.concatenate(([True], np.diff(k_tf) > 0))  # two frames on one tick: the first
    k_tf, pos, u = k_tf[keep], pos[keep], u[keep]
    n = int(k_tf[-1]) + 1
    grid = np.arange(n, dtype=np.int64)
    idx = np.searchsorted(k_tf, grid, side="right") - 1
    u_g = u[idx]
    pos_g = np.interp(grid, k_tf, pos) * 1e-3
    gaps = int(np.sum(np.diff(k_tf) > 1))

    def on_grid(name: str) -> np.ndarray | None:
        ts, v = series[name]
        if ts.size < 2:
            return None
        k = _ticks(ts, t0, dt)
        ok = np.concatenate(([True], np.diff(k) > 0))
        return np.interp(grid, k[ok], v[ok])

    frames = {name: int(series[name][0].size) for name in ("pos_mm", "p_h_bar")}
    periods = {}
    for name, msg in (("pos_mm", "TelemetryFast"), ("p_h_bar", "Pressures")):
        ts = series[name][0]
        if ts.size >= 2:
            periods[msg] = float(np.median(np.diff(ts)) * 1e3)
    return Log(source=source, node=node, dt=dt, t=grid * dt, u_rpm=u_g, pos_m=pos_g, p_h_bar=on_grid("p_h_bar"),
               p_r_bar=on_grid("p_r_bar"), load_n=on_grid("load_n"),
               frames={"TelemetryFast": frames["pos_mm"], "Pressures": frames["p_h_bar"]}, periods_ms=periods,
               gaps=gaps)


def load_log(path: str, node: int, dt: float, dbc: str | None = None) -> Log:
    """The log of ``node`` on the grid; BadInput names what is missing."""
    if not Path(path).is_file():
        raise BadInput(f"no such file: {path}")
    try:
        series, by_node = read_series(path, node, dbc)
    except BadInput:
        raise
    except Exception as e:  # python-can's readers raise many kinds
        raise BadInput(f"cannot read {path}: {type(e).__name__}: {e}") from e
    missing = [f"TelemetryFast.{s}" for (m, s), name in SIGNALS.items()
               if m == "TelemetryFast" and series[name][0].size < 2]
    if missing:
        others = sorted(set(by_node) - {node})
        hint = f"; the log has TelemetryFast of node {', '.join(map(str, others))} (--node)" if others else ""
        raise BadInput(f"{path}: no {' and '.join(missing)} samples of node {node}: the fit needs the position "
                       f"and the motor command{hint}")
    missing = [f"Pressures.{s}" for (m, s), name in SIGNALS.items()
               if m == "Pressures" and s != "LoadForce" and series[name][0].size < 2]
    if missing:
        raise BadInput(f"{path}: no {' and '.join(missing)} samples of node {node}: without the chamber pressures "
                       "the position alone does not separate the moving mass, the viscous friction and the motor "
                       "time constant (docs/notes/identification.md); log the Pressures frames with TelemetryFast")
    return resample(series, dt, path, node)


# --------------------------------------------------------------------------------------------------------------
# the prior plant file


def read_prior(path: str) -> tuple[str, dict[str, float]]:
    """The prior file's text and its numeric values by "section.key"."""
    try:
        ini = ini_text.read_ini(path)
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, ini_text.IniError) as e:
        raise BadInput(f"prior plant file: {e}") from e
    vals: dict[str, float] = {}
    for sec, kv in ini.items():
        for k, v in kv.items():
            try:
                vals[f"{sec}.{k}"] = float(v)
            except ValueError:
                pass
    for key in [p.key for p in PARAMS if p.key not in (None, LEAK_TOTAL)] + [LEAK_PUMP, LEAK_INTERNAL, STRIBECK_KEY,
                                                                          "motor.speed_limit_rpm", "cylinder.stroke_m"]:
        if key not in vals:
            raise BadInput(f"{path}: no [{key.split('.')[0]}] {key.split('.')[1]} (a complete plant file is "
                           "needed: params/eha_default.ini is the template)")
    vals[LEAK_TOTAL] = vals[LEAK_PUMP] + vals[LEAK_INTERNAL]
    return text, vals


def split_leakage(total: float, prior: dict[str, float]) -> dict[str, float]:
    """The pump and the internal leakage of a total, in the prior's ratio (all to the pump when the prior has none)."""
    share = prior[LEAK_PUMP] / prior[LEAK_TOTAL] if prior[LEAK_TOTAL] > 0 else 1.0
    return {LEAK_PUMP: total * share, LEAK_INTERNAL: total * (1.0 - share)}


# --------------------------------------------------------------------------------------------------------------
# the replay


def default_binary() -> str:
    env = os.environ.get("ASSG_SIL")
    if env:
        return env
    return str(Path(__file__).resolve().parents[2] / "build" / "host" / "assg_sil")


class Replayer:
    """One ``assg_sil --replay --batch`` process on a log's command: run() replays parameter sets."""

    OUTPUTS = ("pos_m", "p_h_bar", "p_r_bar")

    def __init__(self, binary: str, prior: str, t: np.ndarray, u: np.ndarray, load: np.ndarray | None,
                 y0: float) -> None:
        self.n = int(t.size)
        self._dir = tempfile.TemporaryDirectory(prefix="assg-ident-")
        csv = Path(self._dir.name) / "replay.csv"
        cols = [t, u] + ([load] if load is not None else [])
        header = "t_s,u_rpm" + (",load_n" if load is not None else "")
        np.savetxt(csv, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.9g")
        self.cmd = [binary, "--replay", str(csv), "--plant", prior, "--y0", repr(float(y0)), "--outputs",
                    ",".join(self.OUTPUTS), "--batch"]
        try:
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE)
        except OSError as e:
            raise FitError(f"cannot run the replay {binary}: {e} (make sil-bin builds it; --bin or $ASSG_SIL "
                           "names another)") from e
        self.replays = 0
        self.seconds = 0.0

    def run_many(self, sets: Sequence[dict[str, float]]) -> list[np.ndarray | str]:
        """For each set {"section.key": value} the outputs (n x 3) or the runner's error line."""
        start = time.perf_counter()
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            for s in sets:
                line = " ".join(f"plant.{k}={v!r}" for k, v in s.items())
                self.proc.stdin.write(line.encode() + b"\n")
            self.proc.stdin.flush()
        except BrokenPipeError as e:
            raise FitError(f"the replay ended: {self._stderr()}") from e
        out: list[np.ndarray | str] = []
        for _ in sets:
            head = self.proc.stdout.readline().decode().strip()
            if head.startswith("ok "):
                rows = int(head.split()[1])
                data = b"".join(self.proc.stdout.readline() for _ in range(rows))
                arr = np.array(data.split(), dtype=float)
                if arr.size != rows * len(self.OUTPUTS):
                    raise FitError(f"the replay wrote a short block ({arr.size} values for {rows} rows)")
                out.append(arr.reshape(rows, len(self.OUTPUTS)))
            elif head.startswith("error "):
                out.append(head[6:])
            else:
                raise FitError(f"the replay ended: {self._stderr() or head or 'no output'}")
        self.replays += len(sets)
        self.seconds += time.perf_counter() - start
        return out

    def _stderr(self) -> str:
        self.proc.poll()
        if self.proc.returncode is None:
            return ""
        assert self.proc.stderr is not None
        return self.proc.stderr.read().decode(errors="replace").strip()

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()
        self._dir.cleanup()


# --------------------------------------------------------------------------------------------------------------
# the model: parameters <-> x, residuals


class Model:
    """x (one entry per free parameter: ln(value / start) for the plant parameters, the delay in ms) to the
    replayed outputs and the weighted residuals on samples [0, n_fit)."""

    def __init__(self, log: Log, prior: dict[str, float], replayer: Replayer, n_fit: int) -> None:
        self.log = log
        self.prior = prior
        self.rep = replayer
        self.n_fit = n_fit
        self.start = {p.name: self._start(p) for p in PARAMS}
        self.has_p = log.p_h_bar is not None and log.p_r_bar is not None
        self.sigma = self.best_case_sigma()
        self.free: list[Param] = list(PARAMS)
        self.fixed: dict[str, float] = {}  # name -> value kept (the prior)

    def _start(self, p: Param) -> float:
        if p.key is None:
            return 0.0
        v = self.prior[p.key]
        return v if v > 0 else p.start_if_zero

    def best_case_sigma(self) -> dict[str, float]:
        """Each channel's quantisation alone (LSB / sqrt(12)), in the units of the residuals (m, bar)."""
        return {"pos": LSB["pos_mm"] * 1e-3 / math.sqrt(12), "p_h": LSB["p_h_bar"] / math.sqrt(12),
                "p_r": LSB["p_r_bar"] / math.sqrt(12)}

    def values(self, x: np.ndarray) -> dict[str, float]:
        """Every parameter's value (file units, delay in s) at x."""
        out = {p.name: (self.fixed[p.name] if p.name in self.fixed else self._start(p)) for p in PARAMS}
        for p, xi in zip(self.free, x):
            out[p.name] = xi * 1e-3 if p.key is None else self.start[p.name] * math.exp(xi)
        return out

    def x_of(self, vals: dict[str, float]) -> np.ndarray:
        return np.array([vals[p.name] * 1e3 if p.key is None else math.log(vals[p.name] / self.start[p.name])
                         for p in self.free])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [p.lo * 1e3 if p.key is None else math.log(p.lo / self.start[p.name]) for p in self.free]
        hi = [p.hi * 1e3 if p.key is None else math.log(p.hi / self.start[p.name]) for p in self.free]
        return np.array(lo), np.array(hi)

    def plant_sets(self, vals: dict[str, float]) -> dict[str, float]:
        """The --set overrides of a parameter set: the plant keys; the break-away level follows the Coulomb
        level (the prior's ratio of the two, 1 when the prior has none) so that stribeck >= coulomb holds."""
        sets = {p.key: vals[p.name] for p in PARAMS if p.key not in (None, LEAK_TOTAL)}
        sets.update(split_leakage(vals[LEAK_NAME], self.prior))
        c0, s0 = self.prior["mechanics.coulomb_friction_n"], self.prior[STRIBECK_KEY]
        ratio = s0 / c0 if c0 > 0 and s0 >= c0 else 1.0
        sets[STRIBECK_KEY] = vals["Coulomb friction"] * ratio
        return sets

    def outputs(self, raws: np.ndarray, delay_s: float) -> dict[str, np.ndarray]:
        """Replayed outputs on the grid: the position delayed by the sensor delay (linear between samples; the
        first sample before the start)."""
        t = self.log.t[: raws.shape[0]]
        return {"pos": np.interp(t - delay_s, t, raws[:, 0]), "p_h": raws[:, 1], "p_r": raws[:, 2]}

    def measured(self, n: int, start: int = 0) -> dict[str, np.ndarray]:
        lg = self.log
        out = {"pos": lg.pos_m[start:n]}
        if self.has_p:
            assert lg.p_h_bar is not None and lg.p_r_bar is not None
            out["p_h"] = lg.p_h_bar[start:n]
            out["p_r"] = lg.p_r_bar[start:n]
        return out

    def residual_of(self, raws: np.ndarray, delay_s: float, sigma: dict[str, float] | None = None) -> np.ndarray:
        sig = sigma or self.sigma
        pred = self.outputs(raws, delay_s)
        meas = self.measured(raws.shape[0])
        return np.concatenate([(meas[c] - pred[c]) / sig[c] for c in meas])

    def replay(self, vals_list: Sequence[dict[str, float]]) -> list[np.ndarray]:
        res = self.rep.run_many([self.plant_sets(v) for v in vals_list])
        for r, v in zip(res, vals_list):
            if isinstance(r, str):
                raise FitError(f"the replay refused the parameters {self.describe(v)}: {r}")
        return res  # type: ignore[return-value]

    def describe(self, vals: dict[str, float]) -> str:
        return ", ".join(f"{p.name} {vals[p.name]:.4g}" for p in PARAMS)

    def fun_jac(self, x: np.ndarray, sigma: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The residual at x and its Jacobian (forward differences; the delay's column from the same replay)."""
        base = self.values(x)
        sets, cols = [base], []
        for i, p in enumerate(self.free):
            if p.key is not None:
                xp = x.copy()
                xp[i] += FD_STEP
                sets.append(self.values(xp))
                cols.append(i)
        raws = self.replay(sets)
        r0 = self.residual_of(raws[0], base["sensor delay"], sigma)
        jac = np.zeros((r0.size, len(self.free)))
        for j, i in enumerate(cols):
            jac[:, i] = (self.residual_of(raws[j + 1], base["sensor delay"], sigma) - r0) / FD_STEP
        for i, p in enumerate(self.free):
            if p.key is None:
                d = base["sensor delay"] + FD_STEP_DELAY_MS * 1e-3
                jac[:, i] = (self.residual_of(raws[0], d, sigma) - r0) / FD_STEP_DELAY_MS
        return r0, jac


    def jac_central(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The residual at x and its Jacobian by central differences of CD_STEP (the delay's by its shift)."""
        base = self.values(x)
        sets, cols = [base], []
        for i, p in enumerate(self.free):
            if p.key is not None:
                for sgn in (1.0, -1.0):
                    xp = x.copy()
                    xp[i] += sgn * CD_STEP
                    sets.append(self.values(xp))
                cols.append(i)
        raws = self.replay(sets)
        d = base["sensor delay"]
        r0 = self.residual_of(raws[0], d)
        jac = np.zeros((r0.size, len(self.free)))
        for j, i in enumerate(cols):
            jac[:, i] = (self.residual_of(raws[1 + 2 * j], d) - self.residual_of(raws[2 + 2 * j], d)) / (2 * CD_STEP)
        for i, p in enumerate(self.free):
            if p.key is None:
                h = FD_STEP_DELAY_MS * 1e-3
                jac[:, i] = (self.residual_of(raws[0], d + h) - self.residual_of(raws[0], max(d - h, 0.0))) / (
                    (d + h - max(d - h, 0.0)) * 1e3)
        return r0, jac


# --------------------------------------------------------------------------------------------------------------
# checks, fit, identifiability


def check_data(log: Log, prior: dict[str, float]) -> None:
    """Refuse a log that is too short, saturated or without motion (BadInput names it)."""
    dur = log.t[-1] - log.t[0] if log.t.size else 0.0
    if dur < MIN_DURATION_S:
        raise BadInput(f"{log.source}: {dur:.2f} s of TelemetryFast samples of node {log.node}: too short (at least "
                       f"{MIN_DURATION_S:g} s; the identification experiment runs 20 s or more)")
    limit = prior["motor.speed_limit_rpm"]
    sat = float(np.mean(np.abs(log.u_rpm) >= SATURATION_FRACTION * limit))
    if sat > MAX_SATURATED_SHARE:
        raise BadInput(f"{log.source}: the motor command is at the speed limit ({limit:g} rpm, [motor] "
                       f"speed_limit_rpm of the prior) for {100 * sat:.1f} % of the samples (at most "
                       f"{100 * MAX_SATURATED_SHARE:g} %): a saturated run does not show the plant; lower the "
                       "experiment's amplitude or band")
    stroke = prior["cylinder.stroke_m"]
    at_stop = float(np.mean((log.pos_m <= ENDSTOP_MARGIN_M) | (log.pos_m >= stroke - ENDSTOP_MARGIN_M)))
    if at_stop > MAX_SATURATED_SHARE:
        raise BadInput(f"{log.source}: the piston is at an end stop (within {ENDSTOP_MARGIN_M * 1e3:g} mm of 0 or the "
                       f"{stroke:g} m stroke) for {100 * at_stop:.1f} % of the samples (at most "
                       f"{100 * MAX_SATURATED_SHARE:g} %): move the working point inside the stroke")
    span_mm = float(np.ptp(log.pos_m)) * 1e3
    if span_mm < MIN_MOTION_MM:
        raise BadInput(f"{log.source}: the position moves {span_mm:.3f} mm peak to peak (at least "
                       f"{MIN_MOTION_MM:g} mm): the experiment did not excite the plant")


@dataclass
class Verdict:
    name: str
    determined: bool
    reason: str = ""
    rel_std: float = math.nan      # joint, from the covariance
    marginal_rel: float = math.nan
    information: float = math.nan  # F_ii of x_i (ln value; the delay in ms)


def analyse(jac: np.ndarray, r: np.ndarray, free: Sequence[Param]) -> tuple[list[Verdict], np.ndarray, np.ndarray]:
    """The verdict of each free parameter, the covariance of x (scaled by the residual variance) and the
    correlation matrix."""
    m, n = jac.shape
    s2 = float(r @ r) / max(m - n, 1)
    fim = jac.T @ jac
    cov = s2 * np.linalg.pinv(fim)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    verdicts = []
    for i, p in enumerate(free):
        info = fim[i, i] / s2
        marg = 1.0 / math.sqrt(info) if info > 0 else math.inf
        # rel_std and marginal_rel are of ln(value), the delay's in ms
        v = Verdict(p.name, True, rel_std=float(sd[i]), marginal_rel=marg, information=float(info))
        verdicts.append(v)
    return verdicts, cov, corr


def delay_limits_ms() -> tuple[float, float]:
    """The delay's standard error limits [ms]: marginal and joint (half a control period and a tenth)."""
    return 0.5, 0.5


def _worst_over(verdicts: list[Verdict], free: Sequence[Param], attr: str, limit: float,
                limit_delay_ms: float) -> int | None:
    """The index of the free parameter furthest above its limit of ``attr`` (relative; the delay's in ms), or
    None when none is above."""
    over = [(getattr(v, attr) / (limit if p.key else limit_delay_ms), i) for i, (v, p) in enumerate(zip(verdicts, free))]
    over = [o for o in over if o[0] > 1.0]
    return max(over)[1] if over else None


def _std_text(p: Param, x: float) -> str:
    return f"{100 * x:.3g} %" if p.key else f"{x:.3g} ms"


def pick_undetermined(verdicts: list[Verdict], corr: np.ndarray, free: Sequence[Param]) -> tuple[int, str] | None:
    """The free parameter to keep at its prior next, and why: low sensitivity first, then the weaker of the most
    correlated pair, then a joint standard error above the limit; None when every one is determined."""
    marg_lim_d, joint_lim_d = delay_limits_ms()
    i = _worst_over(verdicts, free, "marginal_rel", MAX_MARGINAL_REL, marg_lim_d)
    if i is not None:
        p, v = free[i], verdicts[i]
        lim = _std_text(p, MAX_MARGINAL_REL if p.key else marg_lim_d)
        return i, (f"low sensitivity: the log alone determines it to a standard error of "
                   f"{_std_text(p, v.marginal_rel)} (Fisher information {v.information:.3g}; limit {lim})")
    n = len(free)
    best = None
    for i in range(n):
        for j in range(i + 1, n):
            c = corr[i, j]
            if np.isfinite(c) and abs(c) > MAX_CORRELATION and (best is None or abs(c) > abs(best[0])):
                best = (c, i, j)
    if best is not None:
        c, i, j = best
        weak, other = (i, j) if verdicts[i].information * _w(free[i]) < verdicts[j].information * _w(free[j]) else (j, i)
        return weak, (f"correlated with the {free[other].name} (correlation {c:+.3f}, limit {MAX_CORRELATION:g}): "
                      "the log determines only a combination of the two")
    i = _worst_over(verdicts, free, "rel_std", MAX_JOINT_REL, joint_lim_d)
    if i is not None:
        return i, f"poorly determined together with the others: standard error {_std_text(free[i], verdicts[i].rel_std)}"
    return None


def _w(p: Param) -> float:
    """The delay's information is per ms, the others' per unit of ln: compare the delay's as per 10 % of 3 ms."""
    return 1.0 if p.key is not None else 0.3 ** 2


@dataclass
class Result:
    values: dict[str, float]
    verdicts: dict[str, Verdict]
    ci: dict[str, tuple[float, float]]
    corr: np.ndarray
    corr_names: list[str]
    rms_fit: dict[str, float]
    rms_val: dict[str, float]
    rms_val_prior: dict[str, float]
    sigma: dict[str, float]
    pred: dict[str, np.ndarray]
    n_fit: int
    replays: int
    replay_ms: float
    nfev: int
    kept: dict[str, str]


def _rms(model: Model, pred: dict[str, np.ndarray], a: int, b: int) -> dict[str, float]:
    meas = model.measured(b, a)
    return {c: float(np.sqrt(np.mean((meas[c] - pred[c][a:b]) ** 2))) for c in meas}


def precheck(model: Model) -> list[str]:
    """The core parameters the log cannot determine, judged at the prior before any fit: the reasons (empty when
    the experiment excites them).  The information is that of ln(parameter) with each channel's noise taken as
    1 % of the channel's own spread over the fit segment (at least its quantisation): a level a replay of a real
    plant reaches at best.  MIN_INFORMATION was set on SIL logs (docs/identification.md)."""
    meas = model.measured(model.n_fit)
    best = model.best_case_sigma()
    sigma = {c: max(best[c], 0.01 * float(np.std(meas[c]))) for c in meas}
    _, jac = model.fun_jac(np.zeros(len(model.free)), sigma)
    fim = np.sum(jac * jac, axis=0)
    out = []
    for p, info in zip(model.free, fim):
        if p.core and info < MIN_INFORMATION:
            out.append(f"the {p.name} (Fisher information {info:.3g} < {MIN_INFORMATION:g})")
    return out


def fit(log: Log, prior_path: str, prior: dict[str, float], binary: str, validate: float,
        progress=None) -> Result:
    """Fit, decide what is determined, and replay the whole log with the estimate."""
    n = log.t.size
    n_fit = int(round(n * (1.0 - validate)))
    if n_fit < MIN_DURATION_S / log.dt or n - n_fit < 1.0 / log.dt:
        raise BadInput(f"{log.source}: with --validate {validate:g} the fit segment ({n_fit * log.dt:.1f} s) or the "
                       f"validation segment ({(n - n_fit) * log.dt:.1f} s) is too short (at least "
                       f"{MIN_DURATION_S:g} s and 1 s)")
    from scipy.optimize import least_squares

    load = log.load_n if log.load_n is not None else None
    rep = Replayer(binary, prior_path, log.t[:n_fit], log.u_rpm[:n_fit], None if load is None else load[:n_fit],
                   float(log.pos_m[0]))
    model = Model(log, prior, rep, n_fit)
    kept: dict[str, str] = {}
    try:
        missing = precheck(model)
        if missing:
            raise BadInput(f"{log.source}: the experiment did not excite the plant enough to determine "
                           + ", ".join(missing) + ": run the identification experiment (a chirp or PRBS over "
                           "the motor's and the hydraulics' band, docs/identification.md)")
        vals = model.values(np.zeros(len(model.free)))
        # the delay starts at one control period: least_squares' first trust region is the size of x0
        vals[DELAY.name] = log.dt
        nfev = 0
        verdicts: list[Verdict] = []
        corr = np.zeros((0, 0))
        cov = np.zeros((0, 0))
        for rnd in range(MAX_ROUNDS + len(PARAMS)):
            lo, hi = model.bounds()
            x0 = np.clip(model.x_of(vals), lo, hi)
            cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

            def fj(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                key = x.tobytes()
                if key not in cache:
                    cache.clear()
                    cache[key] = model.fun_jac(x)
                return cache[key]

            sol = least_squares(lambda x: fj(x)[0], x0, jac=lambda x: fj(x)[1], bounds=(lo, hi), method="trf",
                                x_scale=1.0, ftol=1e-8, xtol=1e-7, gtol=1e-8, max_nfev=60)
            nfev += int(sol.nfev)
            vals = model.values(sol.x)
            # each channel weighted by its own residual RMS at the optimum, then once more
            raws = model.replay([vals])[0]
            pred = model.outputs(raws, vals["sensor delay"])
            rms = _rms(model, pred, 0, n_fit)
            model.sigma = {c: max(rms[c], model.best_case_sigma()[c]) for c in rms} | {
                c: model.sigma[c] for c in model.sigma if c not in rms}
            if rnd == 0:
                continue  # refit with the residual weights before judging
            r, jac = model.jac_central(model.x_of(vals))
            verdicts, cov, corr = analyse(jac, r, model.free)
            if progress:
                progress(f"round {rnd} ({sol.nfev} evaluations): " + model.describe(vals))
            drop = pick_undetermined(verdicts, corr, model.free)
            if drop is None:
                break
            i, why = drop
            p = model.free[i]
            kept[p.name] = why
            model.fixed[p.name] = 0.0 if p.key is None else prior[p.key]
            model.free = [q for q in model.free if q.name != p.name]
            vals[p.name] = model.fixed[p.name]
            if not model.free:
                break
        else:
            raise FitError("the identifiability decisions did not settle")
    finally:
        replays, secs = rep.replays, rep.seconds
        rep.close()
    # the whole log with the estimate and with the prior (the validation residual of each)
    full = Replayer(binary, prior_path, log.t, log.u_rpm, load, float(log.pos_m[0]))
    try:
        fm = Model(log, prior, full, n)
        fm.fixed = dict(model.fixed)
        fm.free = list(model.free)
        prior_vals = {p.name: (0.0 if p.key is None else prior[p.key]) for p in PARAMS}
        raws = fm.replay([vals, prior_vals])
        pred = fm.outputs(raws[0], vals["sensor delay"])
        pred_prior = fm.outputs(raws[1], 0.0)
    finally:
        replays += full.replays
        secs += full.seconds
        full.close()
    ci = {}
    vd = {v.name: v for v in verdicts}
    for i, p in enumerate(model.free):
        sd = math.sqrt(max(cov[i, i], 0.0)) if cov.size else math.nan
        if p.key is None:
            ci[p.name] = (vals[p.name] - 1.96 * sd * 1e-3, vals[p.name] + 1.96 * sd * 1e-3)
        else:
            ci[p.name] = (vals[p.name] * math.exp(-1.96 * sd), vals[p.name] * math.exp(1.96 * sd))
    for name, why in kept.items():
        vd[name] = Verdict(name, False, why)
    return Result(values=vals, verdicts=vd, ci=ci, corr=corr, corr_names=[p.name for p in model.free],
                  rms_fit=_rms(model, pred, 0, n_fit), rms_val=_rms(model, pred, n_fit, n),
                  rms_val_prior=_rms(model, pred_prior, n_fit, n), sigma=dict(model.sigma), pred=pred, n_fit=n_fit,
                  replays=replays, replay_ms=1e3 * secs / max(replays, 1), nfev=nfev, kept=kept)


# --------------------------------------------------------------------------------------------------------------
# outputs


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def plant_text(prior_text: str, prior_path: str, log_src: str, res: Result, prior: dict[str, float]) -> str:
    """The prior file with each estimate in place of its value, a comment before each changed or kept key."""
    by_key = {p.key: p for p in PARAMS if p.key not in (None, LEAK_TOTAL)}
    leak = next(p for p in PARAMS if p.key == LEAK_TOTAL)
    by_key[LEAK_PUMP] = by_key[LEAK_INTERNAL] = leak
    sets = {p.key: res.values[p.name] for p in PARAMS if p.key not in (None, LEAK_TOTAL) and p.name not in res.kept}
    if leak.name not in res.kept:
        sets.update(split_leakage(res.values[leak.name], prior))
    coul = next(p for p in PARAMS if p.key == "mechanics.coulomb_friction_n")
    if coul.name not in res.kept:
        c0, s0 = prior["mechanics.coulomb_friction_n"], prior[STRIBECK_KEY]
        ratio = s0 / c0 if c0 > 0 and s0 >= c0 else 1.0
        sets[STRIBECK_KEY] = res.values[coul.name] * ratio
    out = [f"# Identified by assg-ident from {Path(log_src).name} with the prior {prior_path} "
           "(docs/identification.md).",
           "# Estimates replace the prior's values in place; the report beside this file has the fit.",
           ]
    d = res.values[DELAY.name]
    if DELAY.name in res.kept:
        out.append(f"# Sensor delay (not a key of this file): not determined ({res.kept[DELAY.name]}).")
    else:
        lo, hi = res.ci[DELAY.name]
        out.append(f"# Sensor delay of the position measurement (not a key of this file; a scenario's [sensor] "
                   f"delay_s): {d * 1e3:.4g} ms (95 % CI {lo * 1e3:.4g} .. {hi * 1e3:.4g} ms).")
    section = None
    for line in prior_text.splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s[1:s.index("]")] if "]" in s else None
        elif section and "=" in s and not s.startswith((";", "#")):
            key = f"{section}.{s.split('=', 1)[0].strip()}"
            indent = line[: len(line) - len(line.lstrip())]
            if key in sets:
                p = by_key.get(key)
                if p is leak:
                    lo, hi = res.ci[p.name]
                    out.append(f"{indent}# assg-ident: the plant sees only the sum of the pump and the internal "
                               f"leakage: {_fmt(res.values[p.name])} (95 % CI {_fmt(lo)} .. {_fmt(hi)}) fitted, "
                               f"split in the prior's ratio; prior {_fmt(prior[key])}")
                elif p is not None:
                    lo, hi = res.ci[p.name]
                    out.append(f"{indent}# assg-ident: {_fmt(sets[key])} (95 % CI {_fmt(lo)} .. {_fmt(hi)}), "
                               f"prior {_fmt(prior[key])}")
                else:
                    out.append(f"{indent}# assg-ident: follows the Coulomb level (the prior's break-away ratio), "
                               f"prior {_fmt(prior[key])}")
                out.append(f"{indent}{key.split('.', 1)[1]} = {_fmt(sets[key])}")
                continue
            p = by_key.get(key)
            if p is not None and p.name in res.kept:
                out.append(f"{indent}# assg-ident: not determined, the prior's value kept: {res.kept[p.name]}")
        out.append(line)
    return "\n".join(out) + "\n"


def write_plot(path: Path, log: Log, res: Result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = [("pos", "position [mm]", 1e3, log.pos_m)]
    if log.p_h_bar is not None and log.p_r_bar is not None:
        chans += [("p_h", "head pressure [bar]", 1.0, log.p_h_bar), ("p_r", "rod pressure [bar]", 1.0, log.p_r_bar)]
    fig, axes = plt.subplots(len(chans) + 1, 1, figsize=(10, 2.4 * (len(chans) + 1)), sharex=True)
    t = log.t
    tb = t[res.n_fit]
    for ax, (c, label, k, meas) in zip(axes, chans):
        ax.plot(t, meas * k, lw=0.8, label="measured")
        ax.plot(t, res.pred[c] * k, lw=0.8, label="replayed (estimate)")
        ax.axvline(tb, color="k", ls="--", lw=0.8)
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"fit segment | validation segment (from {tb:.1f} s)")
    ax = axes[-1]
    for c, label, k, meas in chans:
        r = (meas - res.pred[c]) / res.sigma.get(c, 1.0)
        ax.plot(t, r, lw=0.6, label=f"{label.split(' [')[0]} / {res.sigma.get(c, 1.0) * k:.3g}")
    ax.axvline(tb, color="k", ls="--", lw=0.8)
    ax.set_ylabel("residual / its fit RMS")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _unit_val(p: Param, v: float) -> str:
    return f"{v * 1e3:.4g} ms" if p.key is None else f"{_fmt(v)} {p.unit}"


def report_text(log: Log, res: Result, prior: dict[str, float], prior_path: str, out_path: str,
                png_name: str) -> str:
    units = {"pos": ("mm", 1e3), "p_h": ("bar", 1.0), "p_r": ("bar", 1.0)}
    names = {"pos": "position", "p_h": "head pressure", "p_r": "rod pressure"}
    n = log.t.size
    lines = [f"# Plant identification: {Path(log.source).name}", "",
             f"Log `{log.source}`, node {log.node}: {log.frames.get('TelemetryFast', 0)} TelemetryFast frames "
             f"(every {log.periods_ms.get('TelemetryFast', float('nan')):.3g} ms), "
             f"{log.frames.get('Pressures', 0)} Pressures frames"
             + (f" (every {log.periods_ms['Pressures']:.3g} ms)" if 'Pressures' in log.periods_ms else "")
             + f"; {n} samples on the {log.dt * 1e3:g} ms grid ({n * log.dt:.2f} s), {log.gaps} gaps filled.",
             f"Fit segment 0 .. {res.n_fit * log.dt:.2f} s, validation segment {res.n_fit * log.dt:.2f} .. "
             f"{n * log.dt:.2f} s (replayed from the start of the log, never fitted on).",
             f"Prior `{prior_path}`; the plant file written: `{out_path}`.", "",
             "| parameter | plant file key | prior | estimate | 95 % CI | rel. std. error | status |",
             "|---|---|---|---|---|---|---|"]
    for p in PARAMS:
        v = res.verdicts.get(p.name)
        prior_v = 0.0 if p.key is None else prior[p.key]
        key = (f"`{p.key}`" if p.key not in (None, LEAK_TOTAL) else
               f"the sum of `{LEAK_PUMP}` and `{LEAK_INTERNAL}` (split in the prior's ratio)" if p.key else
               "(none: a scenario's `[sensor] delay_s`)")
        if p.name in res.kept:
            lines.append(f"| {p.name} | {key} | {_unit_val(p, prior_v)} | (prior kept) | | | not determined: "
                         f"{res.kept[p.name]} |")
        else:
            lo, hi = res.ci[p.name]
            rel = (f"{v.rel_std:.3g} ms" if p.key is None else f"{100 * v.rel_std:.2g} %") if v else ""
            lines.append(f"| {p.name} | {key} | {_unit_val(p, prior_v)} | {_unit_val(p, res.values[p.name])} | "
                         f"{_unit_val(p, lo)} .. {_unit_val(p, hi)} | {rel} | fitted |")
    lines += ["", "The confidence intervals come from the Jacobian at the optimum, scaled by the residual variance "
              "(each channel weighted by its own residual RMS); the residuals of a replay are correlated in time, so "
              "they are a lower bound of the uncertainty, not a guarantee. "
              "The Coulomb level carries the prior's break-away (Stribeck) level with it in the same ratio.", "",
              "| residual RMS | fit segment | validation segment | validation, prior plant |", "|---|---|---|---|"]
    for c in res.rms_fit:
        u, k = units[c]
        lines.append(f"| {names[c]} [{u}] | {res.rms_fit[c] * k:.4g} | {res.rms_val[c] * k:.4g} | "
                     f"{res.rms_val_prior[c] * k:.4g} |")
    if len(res.corr_names) > 1:
        lines += ["", "Correlations of the fitted parameters (above 0.5 in magnitude):", ""]
        pairs = [(res.corr[i, j], res.corr_names[i], res.corr_names[j]) for i in range(len(res.corr_names))
                 for j in range(i + 1, len(res.corr_names)) if abs(res.corr[i, j]) > 0.5]
        lines += [f"- {a} / {b}: {c:+.3f}" for c, a, b in pairs] or ["- none"]
    lines += ["", f"Replays: {res.replays} of the C plant (`assg_sil --replay --batch`), "
              f"{res.replay_ms:.0f} ms each on average (this machine, this run); {res.nfev} evaluations of the "
              "optimiser.", "", f"![measured and replayed]({png_name})", ""]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------------------
# the command line


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Identify the plant of a logged run (docs/identification.md).")
    # --run (the experiment on the ECU, then this fit) is assg_tools.ident_run's: main() hands it over
    p.add_argument("log", nargs="?", help="log (.blf .asc .csv .log .trc; .mf4 with asammdf) or decoded CSV")
    p.add_argument("--out", required=True, help="plant file to write (a complete params/eha_default.ini-style file)")
    p.add_argument("--prior", default=None, help="prior plant file (default params/eha_default.ini)")
    p.add_argument("--report", default=None, help="report (default: the --out file's name with .md)")
    p.add_argument("--node", type=busopt.node_arg, default=busopt.default_node(),
                   help="ECU node id 1..31 (default $ASSG_NODE, else 1)")
    p.add_argument("--dbc", help="DBC (default $ASSG_DBC or the package's copy)")
    p.add_argument("--period-ms", type=busopt.positive, default=1.0, help="control period of the ECU [ms] (1)")
    p.add_argument("--validate", type=float, default=0.3,
                   help="share of the log at its end kept for validation, 0.1 .. 0.5 (0.3)")
    p.add_argument("--bin", default=None, help="the runner (default $ASSG_SIL, else build/host/assg_sil)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--run" in argv:  # assg-ident --run --out FILE [bus options]: the experiment, its log, this fit
        from . import ident_run  # noqa: PLC0415 (the CAN side is needed only here)
        argv.remove("--run")
        return ident_run.main(argv)
    args = build_parser().parse_args(argv)
    say = (lambda m: None) if args.quiet else (lambda m: print(f"{PROG}: {m}", file=sys.stderr))
    if args.log is None:
        print(f"{PROG}: error: give a LOG to fit (--help for the usage)", file=sys.stderr)
        return 2
    if not 0.1 <= args.validate <= 0.5:
        print(f"{PROG}: error: --validate {args.validate:g}: expected 0.1 .. 0.5", file=sys.stderr)
        return 2
    prior_path = args.prior or str(Path(__file__).resolve().parents[2] / "params" / "eha_default.ini")
    binary = args.bin or default_binary()
    out = Path(args.out)
    report = Path(args.report) if args.report else out.with_suffix(".md")
    png = report.with_name(report.stem + ".png")
    try:
        prior_text, prior = read_prior(prior_path)
        log = load_log(args.log, args.node, args.period_ms * 1e-3, args.dbc)
        check_data(log, prior)
        say(f"{log.t.size} samples ({log.t.size * log.dt:.1f} s); fitting")
        res = fit(log, prior_path, prior, binary, args.validate, progress=say)
    except BadInput as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except FitError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    text = plant_text(prior_text, prior_path, args.log, res, prior)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    write_plot(png, log, res)
    report.write_text(report_text(log, res, prior, prior_path, str(out), png.name), encoding="utf-8")
    for p in PARAMS:
        if p.name in res.kept:
            say(f"{p.name}: not determined, prior kept ({res.kept[p.name]})")
        else:
            say(f"{p.name}: {_unit_val(p, res.values[p.name])}")
    say(f"wrote {out}, {report}, {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
