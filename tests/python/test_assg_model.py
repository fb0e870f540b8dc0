"""The full ASSG step (assg_ctrl_step) against an independent double-precision model.

The model (tests/python/assg_model.py) is written from the paper, docs/controller.md,
docs/gm11.md, docs/fuzzy.md and the public headers, not from lib/assg/src.  The C side is
tests/tools/assg_trace.c in both number builds ($ASSG_TRACE, $ASSG_TRACE_FIXED, built by
`make model-trace`, a prerequisite of `make test-python`).

Input: the sinusoid of scenarios/sine.ini (4 s), with a plant-like measurement: the true
piston position of a closed-loop SIL run ($ASSG_SIL, build/host/assg_sil) plus the sensor
noise of the scenario's [noise] section, re-created here with a fixed seed.  The SAME
(r, y) stream goes to the C and to the model: open loop on the measurement, so no feedback
can make them diverge.

Every step is compared, every signal the public API reports: u and the ASPID internals
(e, de, int e, S, u_pid, u_sw, u_raw, the gains before and after eq. 21, the adaptation
and clipping flags) and the SGP internals (delta, delta_AS, gamma, y_hat, r_hat, the
residual, its GM2 prediction, du).  The tolerances and where they come from are in
`tolerances()` and docs/notes/assg_model.md.

Discrete decisions (output clipped or not, |S| inside the dead zone or not) can fall
either way when the deciding value lies within rounding of its threshold.  Such a flip is
accepted only if the value is within its tolerance of the threshold; the model then takes
the C's gains and clipping state, and the comparison goes on.  Any other mismatch of a
flag is a failure, and flips may not exceed 1 % of the steps.
"""

from __future__ import annotations

import configparser
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from assg_model import AssgModel  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "params" / "ctl_assg.ini"
SCENARIO = ROOT / "scenarios" / "sine.ini"
TRAPEZOID = ROOT / "scenarios" / "trapezoid.ini"
TRAPEZOID_S = 6.0                # rest, rise, hold high, fall, hold low: one whole cycle
PLANT = ROOT / "params" / "eha_default.ini"
DURATION_S = 4.0
SEED = 20261219

# The configurations compared (--set overrides of params/ctl_assg.ini).
CONFIGS = {
    # the tuned controller as committed: predictor on, k_sg = -1.4, comp_limit 20 rpm
    "tuned": [],
    # a strong compensation: eq. 41 matters (|du| runs into comp_limit = 15 rpm), GM2 bends more
    # (level 1 mm)
    "compensation": ["sgp.k_sg=-150", "sgp.comp_limit_rpm=15", "sgp.gm2_level_mm=1"],
    # fast adaptation without leakage: every gain runs into its bounds (projection)
    "bounds": ["adapt.eta_p=5e-4", "adapt.eta_i=0.05", "adapt.eta_d=2e-8", "adapt.leak=0"],
    # a tight actuator limit, a wide dead zone and a strong leakage: clipping, the frozen
    # integrator, no adaptation while clipped, the dead zone and the sigma modification
    "clipped": ["loop.u_max_rpm=40", "adapt.s_dead=2500", "adapt.leak=0.01"],
    # the paper's prediction at full weight over 1-4 samples (the tuned file predicts only
    # 0.03-0.05 samples ahead, at weight 0.48)
    "full_prediction": ["sgp.pred_weight=1", "sgp.delta_min=1", "sgp.delta_max=4", "sgp.delta_init=2"],
}

FLAGS = ("adapted", "sat_dir")


def _binary(var: str, default: str, target: str) -> Path:
    path = Path(os.environ.get(var, ROOT / "build" / "host" / default))
    if not path.is_file():
        pytest.fail(f"{path} not found: run `make {target}` (or `make test-python`, which builds it)")
    return path


@pytest.fixture(scope="module")
def drivers() -> dict[str, Path]:
    return {
        "float": _binary("ASSG_TRACE", "assg_trace", "model-trace"),
        "fixed": _binary("ASSG_TRACE_FIXED", "assg_trace-fixed", "model-trace"),
    }


def sil_measurement(sil: Path, workdir: Path, scenario: Path = SCENARIO,
                    duration_s: float = DURATION_S) -> list[tuple[float, float]]:
    """(r, y) in mm: the SIL's reference and true position, plus the scenario's sensor noise."""
    text = scenario.read_text().replace("duration_s = 20", f"duration_s = {duration_s:g}")
    assert f"duration_s = {duration_s:g}" in text, f"{scenario} no longer has duration_s = 20"
    scen = workdir / f"short_{scenario.name}"
    scen.write_text(text)
    csv = workdir / "sil.csv"
    p = subprocess.run([str(sil), "--scenario", str(scen), "--controller", "assg", "--params", str(PARAMS),
                        "--plant", str(PLANT), "--csv", str(csv)], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, f"{sil} failed ({p.returncode}): {p.stderr}"
    data = np.genfromtxt(csv, delimiter=",", names=True)
    noise = configparser.ConfigParser(inline_comment_prefixes=(";",))
    noise.read(scenario)
    q = float(noise["noise"]["quantisation_m"])
    white = float(noise["noise"]["white_std_m"])
    amp = float(noise["noise"]["sine_amp_m"])
    f = float(noise["noise"]["sine_freq_hz"])
    rng = np.random.default_rng(SEED)
    t = data["t_s"]
    y = data["pos_m"] + rng.normal(0.0, white, t.size) + amp * np.sin(2 * math.pi * f * t)
    y = np.round(y / q) * q
    return [(float(r) * 1e3, float(v) * 1e3) for r, v in zip(data["ref_m"], y)]


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> list[tuple[float, float]]:
    sil = _binary("ASSG_SIL", "assg_sil", "sil-bin")
    return sil_measurement(sil, tmp_path_factory.mktemp("assg_model"))


@pytest.fixture(scope="module")
def trapezoid_samples(tmp_path_factory) -> list[tuple[float, float]]:
    sil = _binary("ASSG_SIL", "assg_sil", "sil-bin")
    return sil_measurement(sil, tmp_path_factory.mktemp("assg_model_trap"), TRAPEZOID, TRAPEZOID_S)


def run_driver(binary: Path, sets: list[str], samples) -> tuple[dict, list[dict]]:
    args = [str(binary), "--params", str(PARAMS)]
    for s in sets:
        args += ["--set", s]
    text = "".join(f"{r!r} {y!r}\n" for r, y in samples)
    p = subprocess.run(args, input=text, capture_output=True, text=True, check=True)
    lines = p.stdout.splitlines()
    assert lines[0].startswith("#cfg "), lines[0]
    cfg = json.loads(lines[0][5:])
    header = lines[1].split(",")
    rows = [dict(zip(header, map(float, ln.split(",")))) for ln in lines[2:] if not ln.startswith("#")]
    assert len(rows) == len(samples)
    assert lines[-1].startswith("#end "), lines[-1]
    return cfg, rows


SIGNALS = ("u", "u_raw", "u_pid", "u_sw", "u_add", "du", "e", "de", "ie", "s", "kp", "ki", "kd", "kp_next",
           "ki_next", "kd_next", "delta", "delta_as", "gamma", "y_hat", "r_hat", "resid", "resid_hat")
K_PROBE = 10.0
U_VIA_S = ("u_sw", "u_raw", "u")   # the signals downstream of S through the switching term
_SPREAD_CACHE: dict[tuple, dict[str, float]] = {}


def _resync(model: AssgModel, ref: dict) -> None:
    """Continue from the other side's adaptive gains and clipping state (after a borderline flip)."""
    model.k = [ref["kp_next"], ref["ki_next"], ref["kd_next"]]
    model.sat_dir = int(ref["sat_dir"])


def probe_spread(cfg: dict, samples) -> dict[str, float]:
    """Largest |probe - model| per signal over the run: how far the build's rounding moves each signal.

    The probe is the same double model with every stage's result rounded to the build's format
    (AssgModel.set_rounding: binary32, or Q16.16 / Q4.27 / Q32.32 and the reciprocals the
    instance holds), one rounding per stage and sample.  Run on the very samples and
    configuration of the comparison, it measures the conditioning of this run: the
    amplification of a rounding through GM(1,1) (a level of 1632 mm on a 250 mm signal), the
    fuzzy inputs eps / r_scale with r_scale = 0.02 mm, the difference quotients over
    dt = 1 ms, c1 = 1150 and c0 = 30000 in S, and eq. 21's integration of S x.
    """
    key = (json.dumps(cfg, sort_keys=True), len(samples), samples[0], samples[-1])
    if key in _SPREAD_CACHE:
        return _SPREAD_CACHE[key]
    clean, probe = AssgModel(cfg), AssgModel(cfg)
    probe.set_rounding(cfg["build"])
    spread = dict.fromkeys(SIGNALS, 0.0)
    for r, y in samples:
        o, p = clean.step(r, y), probe.step(r, y)
        flipped = any(int(o[f]) != int(p[f]) for f in FLAGS)
        for k in SIGNALS:
            if flipped and k in ("kp_next", "ki_next", "kd_next"):
                continue
            spread[k] = max(spread[k], abs(o[k] - p[k]))
        if flipped:
            _resync(probe, o)
    _SPREAD_CACHE[key] = spread
    return spread


def tolerances(cfg: dict, rows: list[dict], samples) -> dict[str, float]:
    """Absolute tolerance per signal: K_PROBE times the probe's spread, plus the report's resolution.

    - K_PROBE = 10: the probe rounds once per stage; the C rounds inside the stages too (the
      GM(1,1) sums, the fuzzy products, the filter updates), and its rounding errors are another
      realisation of the same kind of error.  For the integrated states (int e, and the gains,
      which sum 4000 increments eta S x like a random walk) one realisation can end several
      times further out than another: over the runs of this file the worst C error is 5.5 times
      the probe's spread (ki, float build, trapezoid), every other signal at most 3.4 times
      (docs/notes/assg_model.md).  10 leaves a margin and still sees a 1 % change of a rate of
      eq. 21, of k_SG, c1 or gamma_L, and an off-by-one in eq. 30 (the tests below).
    - resolution: the value as reported.  Fixed build: two LSB of Q16.16 (the gains and int e are
      held in Q32.32 but reported through assg_real_t, 1 LSB of rounding).  Float build: two
      ulps of binary32 at the largest magnitude the signal has in the run.
    """
    spread = probe_spread(cfg, samples)
    tol = {}
    for k in SIGNALS:
        if cfg["build"] == "fixed":
            res = 2.0 * 2.0 ** -16
        else:
            big = max(abs(r[k]) for r in rows)
            res = 2.0 * (2.0 ** (math.frexp(big)[1] - 24) if big > 0 else 2.0 ** -149)
        tol[k] = K_PROBE * spread[k] + res
    return tol


class Comparison:
    """Model and C step by step, with the re-synchronisation of borderline flips."""

    def __init__(self, cfg: dict, rows: list[dict], samples, model: AssgModel | None = None,
                 tol: dict[str, float] | None = None):
        self.cfg = cfg
        self.rows = rows
        self.model = model if model is not None else AssgModel(cfg)
        self.tol = tol if tol is not None else tolerances(cfg, rows, samples)
        self.worst = {k: (0.0, -1) for k in self.tol}      # largest |err| / tol and its step
        self.flips: list[tuple[int, str]] = []
        self.bad: list[str] = []
        self.outputs: list[dict] = []

    def _flip_ok(self, name: str, row: dict, flipped: list[str]) -> bool:
        c = self.cfg
        if name == "sat_dir":
            margin = min(abs(row["u_raw"] - c["u_max"]), abs(row["u_raw"] - c["u_min"]))
            return margin <= self.tol["u_raw"]
        # adapted = |S| > s_dead and not clipped: borderline if S is near the dead zone, or if the
        # clipping flag flipped in the same step (checked on its own)
        return abs(abs(row["s"]) - c["s_dead"]) <= self.tol["s"] or "sat_dir" in flipped

    def run(self) -> "Comparison":
        m = self.model
        for i, row in enumerate(self.rows):
            if row["status"] != 0:
                self.bad.append(f"step {i}: C status {row['status']:g}")
                break
            o = m.step(row["r"], row["y"])
            self.outputs.append(o)
            flipped = [f for f in FLAGS if int(o[f]) != int(row[f])]
            for f in flipped:
                if self._flip_ok(f, row, flipped):
                    self.flips.append((i, f))
                else:
                    self.bad.append(f"step {i}: {f} C {row[f]:g} model {o[f]:g} (not near its threshold)")
            # eqs. 22-23: u_sw = k_max sat(S / beta) is Lipschitz with k_max / beta, so a difference
            # of S (checked on its own, above its tolerance it fails there) moves u_sw, u_raw and u
            # by up to k_max / beta |dS|; near the knee of sat that exceeds u_sw's own probe spread
            # (one step of 4,000 reached 1.6 x the tolerance with an S 0.07 x its tolerance apart)
            via_s = self.cfg["k_max"] * m.inv["beta"] * abs(o["s"] - row["s"])
            for k, t in self.tol.items():
                if flipped and k in ("kp_next", "ki_next", "kd_next"):
                    continue
                err = abs(o[k] - row[k]) / (t + via_s if k in U_VIA_S else t)
                if err > self.worst[k][0]:
                    self.worst[k] = (err, i)
            if flipped:
                _resync(m, row)   # the C took the other branch within rounding: continue from its state
        return self

    def failures(self) -> list[str]:
        out = list(self.bad)
        for k, (err, i) in self.worst.items():
            if err > 1.0:
                row, o = self.rows[i], self.outputs[i]
                out.append(f"{k}: step {i}: C {row[k]:.9g} model {o[k]:.9g}, |diff| = {err:.3g} x tolerance "
                           f"{self.tol[k]:.3g}")
        if len(self.flips) > 0.01 * len(self.rows):
            out.append(f"{len(self.flips)} borderline flips in {len(self.rows)} steps (more than 1 %)")
        return out


def compare(binary: Path, sets: list[str], samples, model_patch=None) -> Comparison:
    cfg, rows = run_driver(binary, sets, samples)
    model = AssgModel(cfg)
    if model_patch is not None:
        model_patch(model)
    return Comparison(cfg, rows, samples, model).run()


@pytest.mark.parametrize("build", ["float", "fixed"])
@pytest.mark.parametrize("config", list(CONFIGS))
def test_assg_step_should_match_the_double_model(drivers, samples, build, config):
    cmp_ = compare(drivers[build], CONFIGS[config], samples)
    fails = cmp_.failures()
    assert not fails, f"{build} build, config {config}:\n  " + "\n  ".join(fails[:20])
    rows = cmp_.rows
    # the configuration really exercises what it is there for
    assert sum(r["gm1_status"] == 0 for r in rows) > 0.9 * len(rows), "GM1 fit rarely succeeded"
    assert max(abs(r["y_hat"] - r["y"]) for r in rows) > 1e-3, "the prediction never moved y_hat"
    assert max(abs(r["du"]) for r in rows) > 0.0, "no compensation (eq. 41)"
    if config == "compensation":
        assert max(abs(r["du"]) for r in rows) == cmp_.cfg["comp_limit"], "|du| never reached comp_limit"
    if config == "bounds":
        both = 0
        for g in ("kp", "ki", "kd"):
            vals = [r[g + "_next"] for r in rows]
            lo, hi = min(vals) == cmp_.cfg[g + "_min"], max(vals) == cmp_.cfg[g + "_max"]
            assert lo or hi, f"{g} never reached a bound"
            both += lo and hi
        assert both >= 2, "fewer than two gains reached both of their bounds"
    if config == "clipped":
        assert sum(r["sat_dir"] != 0 for r in rows) > 50, "the output was rarely clipped"
        assert sum(r["adapted"] == 0 and r["sat_dir"] == 0 for r in rows) > 50, "the dead zone never acted"


@pytest.mark.parametrize("build", ["float", "fixed"])
@pytest.mark.parametrize("config", ["tuned", "clipped"])
def test_assg_step_should_match_the_double_model_on_the_trapezoid(drivers, trapezoid_samples, build, config):
    """The trapezoid of scenarios/trapezoid.ini: holds with a nearly constant output (GM(1,1) near a = 0)."""
    cmp_ = compare(drivers[build], CONFIGS[config], trapezoid_samples)
    fails = cmp_.failures()
    assert not fails, f"{build} build, config {config}, trapezoid:\n  " + "\n  ".join(fails[:20])
    assert sum(r["gm1_status"] == 0 for r in cmp_.rows) > 0.9 * len(cmp_.rows), "GM1 fit rarely succeeded"


# ---- the comparison must be able to fail -----------------------------------------------------

def _scale(key: str, factor: float):
    def patch(model: AssgModel) -> None:
        model.c[key] *= factor
        model.__init__(model.c)
    return patch


def _eta(j: int, factor: float):
    def patch(model: AssgModel) -> None:
        model.eta[j] *= factor
    return patch


def _gamma_l(model: AssgModel) -> None:
    model.gamma_c[3] *= 0.99


def _gm_exponent(model: AssgModel) -> None:
    """The classic off-by-one of eq. 30: the exponent counted from k = 0 instead of k = 1."""
    for gm in (model.gm1, model.gm2):
        orig = gm.predict
        gm.predict = lambda delta, orig=orig: orig(delta + 1.0)


PERTURBATIONS = {
    "eq21_eta_p_plus_1pct": ("bounds", _eta(0, 1.01)),
    "eq21_eta_i_plus_1pct": ("tuned", _eta(1, 1.01)),
    "eq41_k_sg_plus_1pct": ("compensation", _scale("k_sg", 1.01)),
    "eq9_c1_plus_1pct": ("tuned", _scale("c1", 1.01)),
    "eq30_exponent_off_by_one": ("tuned", _gm_exponent),
    # the AEF's gamma acts through the prediction: perturbed where the prediction has its full weight
    "aef_gamma_l_minus_1pct": ("full_prediction", _gamma_l),
}


@pytest.mark.parametrize("build", ["float", "fixed"])
@pytest.mark.parametrize("name", list(PERTURBATIONS))
def test_comparison_should_fail_when_the_model_is_perturbed(drivers, samples, build, name):
    config, patch = PERTURBATIONS[name]
    cmp_ = compare(drivers[build], CONFIGS[config], samples, model_patch=patch)
    assert cmp_.failures(), f"a perturbed model ({name}) still matched the {build} build"


@pytest.mark.parametrize("build", ["float", "fixed"])
def test_comparison_should_fail_when_the_c_is_perturbed(drivers, samples, build):
    """The C runs with eta_i 1 % above the file's value, the model with the file's value."""
    base_cfg, _ = run_driver(drivers[build], [], samples[:1])
    ini = configparser.ConfigParser(inline_comment_prefixes=(";",))
    ini.read(PARAMS)
    perturbed = float(ini["adapt"]["eta_i"]) * 1.01
    cfg, rows = run_driver(drivers[build], [f"adapt.eta_i={perturbed!r}"], samples)
    model_cfg = dict(cfg, eta_i=base_cfg["eta_i"])
    cmp_ = Comparison(model_cfg, rows, samples).run()
    assert cmp_.failures(), f"the {build} build with eta_i + 1 % still matched the model"


def report(samples) -> None:
    """python tests/python/test_assg_model.py: worst error / tolerance per signal (for the notes)."""
    bins = {"float": ROOT / "build/host/assg_trace", "fixed": ROOT / "build/host/assg_trace-fixed"}
    for build, b in bins.items():
        for config, sets in CONFIGS.items():
            c = compare(b, sets, samples)
            worst = sorted(c.worst.items(), key=lambda kv: -kv[1][0])
            print(f"{build:5s} {config:12s} flips {len(c.flips):3d}  " +
                  " ".join(f"{k}={v[0]:.2f}" for k, v in worst[:8]))


if __name__ == "__main__":
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        report(sil_measurement(ROOT / "build/host/assg_sil", Path(d)))
