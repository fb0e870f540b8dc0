"""assg-ident (tools/assg_tools/ident.py) on logs of a hidden plant.

The log is a closed-loop SIL run of tests/python/ident_hidden.ini (a chirp under the committed PID on the
default plant with bulk modulus x 0.8, mass x 2.5, viscous friction x 1.4, motor time constant x 1.5, 100 N
Coulomb friction, a 3 ms sensor delay), written as the ECU's TelemetryFast and Pressures frames through
cantools and python-can (tests/python/ident_logs.py), so that it carries the DBC's quantisation.  assg-ident is
given the log and the default plant file only; the hidden values below are the scenario's, copied here as the
reference.  Every parameter the tool reports as determined must lie within 5 % of its hidden value (issue 21);
one it reports as not determined must keep the prior value and say why.  The pump and the internal leakage
enter the plant only as their sum (host_sim/src/eha_plant.c: both flow from head to rod with the pressure
difference): the tool fits the sum and splits it in the prior's ratio, which the hidden plant keeps (it does not
change either leakage), so each is checked against its hidden value too."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

from assg_tools import ident, ini_text
from assg_tools.can import dbc as _dbc
from assg_tools.can.decode import DecodedCsvWriter

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ident_logs import frames, read_sil_csv, write_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
HIDDEN = Path(__file__).resolve().parent / "ident_hidden.ini"
PRIOR = ROOT / "params" / "eha_default.ini"

pytestmark = pytest.mark.needs_build(SIL, "sil-bin")

#: the hidden plant of ident_hidden.ini (file units; the delay in s)
HIDDEN_VALUES = {
    "fluid.bulk_modulus_pa": 8e8,
    "mechanics.mass_kg": 25.0,
    "mechanics.viscous_friction_n_per_m_per_s": 1400.0,
    "mechanics.coulomb_friction_n": 100.0,
    "motor.time_constant_s": 0.015,
    "pump.leakage_m3_per_s_per_pa": 5e-12,
    "cylinder.internal_leakage_m3_per_s_per_pa": 5e-13,
}
HIDDEN_DELAY_S = 0.003
#: what a 20 s chirp with pressures must determine (the leakages may not be)
MUST_DETERMINE = ("fluid.bulk_modulus_pa", "mechanics.mass_kg", "mechanics.viscous_friction_n_per_m_per_s",
                  "mechanics.coulomb_friction_n", "motor.time_constant_s")

SLOW = """[scenario]
name = ident_slow
duration_s = 20
control_period_us = 1000
seed = 4
[trajectory]
shape = sine
offset_m = 0.25
amplitude_m = 0.02
frequency_hz = 0.1
[noise]
quantisation_m = 1e-6
white_std_m = 5e-6
"""


def sil_run(scenario: Path, out: Path) -> dict[str, np.ndarray]:
    r = subprocess.run([str(SIL), "--scenario", str(scenario), "--controller", "pid", "--csv", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return read_sil_csv(out)


@pytest.fixture(scope="module")
def hidden_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    return sil_run(HIDDEN, d / "hidden.csv"), d


@pytest.fixture(scope="module")
def fitted(hidden_run):
    """assg-ident on the BLF log of the hidden run: (status, stderr, plant file, report, log)."""
    run, d = hidden_run
    log = write_log(d / "hidden.blf", frames(run))
    out = d / "my_plant.ini"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = ident.main([str(log), "--out", str(out), "--prior", str(PRIOR), "--bin", str(SIL)])
    return rc, err.getvalue(), out, d / "my_plant.md", log


def comment_before(text: str, key: str) -> str:
    """The '# assg-ident:' comment line right before the line of ``key`` ("" when there is none)."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if re.match(rf"^\s*{re.escape(key)}\s*=", line):
            return lines[i - 1] if i and "assg-ident" in lines[i - 1] else ""
    raise AssertionError(f"{key} is missing")


@pytest.mark.slow
def test_ident_should_find_the_hidden_plant_within_5_percent(fitted):
    rc, err, out, report, _ = fitted
    assert rc == 0, err
    text = out.read_text()
    got = ini_text.read_ini(out)
    prior = ini_text.read_ini(PRIOR)
    # a complete plant file: every section and key of the prior, nothing else
    assert {s: set(kv) for s, kv in got.items()} == {s: set(kv) for s, kv in prior.items()}
    determined = []
    for key, hidden in HIDDEN_VALUES.items():
        sec, k = key.split(".")
        value = float(got[sec][k])
        note = comment_before(text, k)
        if "not determined" in note:
            assert value == float(prior[sec][k]), f"{key}: not determined but not the prior's value"
        else:
            assert note.startswith("# assg-ident: ") and "95 % CI" in note, note
            assert abs(value / hidden - 1) <= 0.05, f"{key}: {value} vs hidden {hidden}"
            determined.append(key)
    assert set(MUST_DETERMINE) <= set(determined), determined
    # the two leakages enter only as their sum: fitted as one, or kept as one, and the file says which
    notes = [comment_before(text, k) for k in ("leakage_m3_per_s_per_pa", "internal_leakage_m3_per_s_per_pa")]
    assert all("only the sum" in n for n in notes) or all("not determined" in n for n in notes), notes
    # the break-away level follows the Coulomb level (the prior has none: the same level)
    assert float(got["mechanics"]["stribeck_friction_n"]) == float(got["mechanics"]["coulomb_friction_n"])
    m = re.search(r"Sensor delay of the position measurement.*?: ([0-9.]+) ms \(95 % CI", text)
    assert m, text[:600]
    assert abs(float(m.group(1)) * 1e-3 / HIDDEN_DELAY_S - 1) <= 0.05


@pytest.mark.slow
def test_ident_should_report_the_validation_residual_and_plot(fitted):
    rc, err, out, report, _ = fitted
    assert rc == 0, err
    md = report.read_text()
    row = re.search(r"^\| position \[mm\] \| ([0-9.e+-]+) \| ([0-9.e+-]+) \| ([0-9.e+-]+) \|$", md, re.M)
    assert row, md
    fit_rms, val_rms, prior_rms = (float(x) for x in row.groups())
    # the validation segment was not fitted on; the quantisation (0.01 mm) and 5 um of sensor noise remain
    assert val_rms < 0.05 and val_rms < prior_rms / 100
    for p in ("head pressure", "rod pressure"):
        r = re.search(rf"^\| {p} \[bar\] \| ([0-9.e+-]+) \| ([0-9.e+-]+) \| ([0-9.e+-]+) \|$", md, re.M)
        assert r and float(r.group(2)) < 0.1 * float(r.group(3)), md
    assert "| fitted |" in md and "only" not in md.split("| sensor delay |")[0].split("leakage (pump + internal)")[0]
    png = report.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"]({png.name})" in md
    # the file it wrote runs in the C plant
    replay = out.with_name("check.csv")
    replay.write_text("t_s,u_rpm,pos_m\n0,0,0.25\n0.001,10,0.25\n")
    r = subprocess.run([str(SIL), "--replay", str(replay), "--plant", str(out)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr


def test_ident_should_read_blf_asc_csv_and_decoded_csv_alike(hidden_run, tmp_path):
    run, _ = hidden_run
    short = {k: v[:3000] for k, v in run.items()}
    msgs = frames(short)
    logs = [write_log(tmp_path / f"r.{ext}", msgs) for ext in ("blf", "asc", "csv")]
    dec = tmp_path / "dec.csv"
    w = DecodedCsvWriter(str(dec), _dbc.load_db())
    for m in msgs:
        w.on_message_received(m)
    w.stop()
    got = [ident.load_log(str(p), 1, 1e-3) for p in logs + [dec]]
    ref = got[0]
    assert ref.t.size == 3000 and ref.p_h_bar is not None
    # the DBC's quantisation is in the samples: 0.01 mm, 0.1 rpm, 0.01 bar
    assert np.allclose(ref.pos_m * 1e5, np.round(ref.pos_m * 1e5), atol=1e-6)
    assert np.allclose(ref.u_rpm * 10, np.round(ref.u_rpm * 10), atol=1e-6)
    assert np.max(np.abs(ref.pos_m - short["y_ctl_m"])) <= 0.5e-5 + 1e-9
    assert np.max(np.abs(ref.p_h_bar - short["p_h_bar"])) <= 0.005 + 1e-9
    for g in got[1:]:
        for a in ("t", "u_rpm", "pos_m", "p_h_bar", "p_r_bar", "load_n"):
            assert np.allclose(getattr(g, a), getattr(ref, a), rtol=0, atol=1e-9), a


def test_ident_should_read_mf4_only_with_asammdf(hidden_run, tmp_path, capsys):
    run, _ = hidden_run
    try:
        import asammdf  # noqa: F401
    except ImportError:
        p = tmp_path / "r.mf4"
        p.write_bytes(b"MDF     4.10    ")
        rc = ident.main([str(p), "--out", str(tmp_path / "o.ini"), "--bin", str(SIL)])
        assert rc == 2
        assert "asammdf" in capsys.readouterr().err
        return
    msgs = frames({k: v[:3000] for k, v in run.items()})
    p = write_log(tmp_path / "r.mf4", msgs)
    g = ident.load_log(str(p), 1, 1e-3)
    assert g.t.size == 3000


@pytest.mark.parametrize("case, expect", [
    ("no_telemetry", "no TelemetryFast.Position and TelemetryFast.MotorCmd samples of node 1"),
    ("other_node", "the log has TelemetryFast of node 1 (--node)"),
    ("no_pressures", "no Pressures.HeadSide and Pressures.RodSide samples of node 1: without the chamber pressures"),
    ("short", "too short"),
    ("saturated", "at the speed limit (1000 rpm"),
    ("end_stop", "at an end stop"),
    ("no_motion", "moves 0.000 mm peak to peak"),
])
def test_ident_should_refuse_bad_data(hidden_run, tmp_path, capsys, case, expect):
    full, _ = hidden_run
    run = {k: v[:8000] for k, v in full.items()}  # 8 s: more than the 5 s minimum
    args = []
    if case == "no_telemetry":
        msgs = [m for m in frames(run) if m.arbitration_id != 0x181]
    elif case == "no_pressures":
        msgs = frames(run, pressures=False)
    elif case == "other_node":
        msgs = frames(run)
        args = ["--node", "2"]
    elif case == "short":
        msgs = frames({k: v[:3000] for k, v in run.items()})
    elif case == "saturated":
        def sat(s):
            s["u_rpm"][2000:3000] = 1000.0
        msgs = frames(run, edit=sat)
    elif case == "end_stop":
        def stop(s):
            s["pos_mm"][2000:3000] = 0.2
        msgs = frames(run, edit=stop)
    else:
        def still(s):
            s["pos_mm"][:] = 250.0
            s["u_rpm"][:] = 0.0
        msgs = frames(run, edit=still)
    log = write_log(tmp_path / "bad.blf", msgs)
    out = tmp_path / "o.ini"
    rc = ident.main([str(log), "--out", str(out), "--bin", str(SIL), *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert expect in err
    assert not out.exists()


def test_ident_should_refuse_a_log_that_does_not_excite_the_plant(tmp_path, capsys):
    """A slow sine (0.1 Hz, 20 mm) on the default plant moves the piston but hardly accelerates it: the moving
    mass and the motor time constant stay below the information limit (their values: docs/identification.md)."""
    scen = tmp_path / "slow.ini"
    scen.write_text(SLOW)
    run = sil_run(scen, tmp_path / "slow.csv")
    log = write_log(tmp_path / "slow.blf", frames(run))
    out = tmp_path / "o.ini"
    rc = ident.main([str(log), "--out", str(out), "--bin", str(SIL)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "did not excite the plant enough to determine the moving mass (Fisher information" in err
    assert "motor time constant" in err
    assert not out.exists()


def test_ident_should_refuse_bad_options(tmp_path, capsys):
    assert ident.main(["--out", str(tmp_path / "o.ini")]) == 2
    assert "give a LOG" in capsys.readouterr().err
    assert ident.main([str(tmp_path / "none.blf"), "--out", str(tmp_path / "o.ini")]) == 2
    assert "no such file" in capsys.readouterr().err
    p = tmp_path / "x.blf"
    write_log(p, [can.Message(timestamp=1.0, arbitration_id=0x181, data=bytes(8))])
    assert ident.main([str(p), "--out", str(tmp_path / "o.ini"), "--validate", "0.9"]) == 2
    assert "--validate" in capsys.readouterr().err


def test_the_decisions_should_set_aside_low_sensitivity_then_the_weaker_of_a_correlated_pair():
    """On a constructed Jacobian: column 2 carries almost nothing (low sensitivity), column 1 is 0.1 x column 0
    plus a little (correlated, with 100 x less information), column 3 is independent."""
    rng = np.random.default_rng(3)
    a, d = 100 * rng.normal(size=2000), 100 * rng.normal(size=2000)
    jac = np.column_stack([a, 0.1 * a + 1e-2 * rng.normal(size=2000), 0.1 * rng.normal(size=2000), d])
    r = rng.normal(size=2000)
    free = list(ident.PARAMS[:4])
    verdicts, cov, corr = ident.analyse(jac, r, free)
    i, why = ident.pick_undetermined(verdicts, corr, free)
    assert i == 2 and why.startswith("low sensitivity")
    keep = [0, 1, 3]
    verdicts, cov, corr = ident.analyse(jac[:, keep], r, [free[k] for k in keep])
    assert abs(corr[0, 1]) > 0.95
    i, why = ident.pick_undetermined(verdicts, corr, [free[k] for k in keep])
    assert keep[i] == 1 and f"correlated with the {free[0].name}" in why
    keep = [0, 3]
    verdicts, cov, corr = ident.analyse(jac[:, keep], r, [free[k] for k in keep])
    assert ident.pick_undetermined(verdicts, corr, [free[k] for k in keep]) is None
    # the relative standard errors are those of least squares: sqrt of s^2 (J'J)^-1
    s2 = float(r @ r) / (2000 - 2)
    assert np.isclose(verdicts[0].rel_std, np.sqrt(s2 / (a @ a)), rtol=1e-2)


def test_the_plant_file_should_keep_an_undetermined_value_and_say_why():
    prior_text, prior = ident.read_prior(str(PRIOR))
    names = [p.name for p in ident.PARAMS]
    values = {n: 1.0 for n in names} | {"bulk modulus": 8e8, "moving mass": 25.0, "Coulomb friction": 50.0,
                                        "leakage (pump + internal)": 1.1e-11, "sensor delay": 0.002}
    kept = {"viscous friction": "low sensitivity: test", "motor time constant": "correlated with the moving mass"}
    res = ident.Result(values=values, verdicts={}, ci={n: (0.5 * values[n], 2 * values[n]) for n in names},
                       corr=np.zeros((0, 0)), corr_names=[], rms_fit={}, rms_val={}, rms_val_prior={}, sigma={},
                       pred={}, n_fit=0, replays=0, replay_ms=0.0, nfev=0, kept=kept)
    text = ident.plant_text(prior_text, str(PRIOR), "run.blf", res, prior)
    p = Path(ident.tempfile.mkdtemp()) / "p.ini"
    p.write_text(text)
    got, want = ini_text.read_ini(p), ini_text.read_ini(PRIOR)
    assert {s: set(kv) for s, kv in got.items()} == {s: set(kv) for s, kv in want.items()}
    assert float(got["fluid"]["bulk_modulus_pa"]) == 8e8 and float(got["mechanics"]["mass_kg"]) == 25
    assert got["mechanics"]["viscous_friction_n_per_m_per_s"] == want["mechanics"]["viscous_friction_n_per_m_per_s"]
    assert got["motor"]["time_constant_s"] == want["motor"]["time_constant_s"]
    assert "not determined, the prior's value kept: low sensitivity: test" in comment_before(
        text, "viscous_friction_n_per_m_per_s")
    assert "correlated with the moving mass" in comment_before(text, "time_constant_s")
    # the leakage sum split 10:1 as in the prior; the break-away level follows the Coulomb level
    assert np.isclose(float(got["pump"]["leakage_m3_per_s_per_pa"]), 1e-11)
    assert np.isclose(float(got["cylinder"]["internal_leakage_m3_per_s_per_pa"]), 1e-12)
    assert float(got["mechanics"]["stribeck_friction_n"]) == 50.0
    assert "2 ms (95 % CI 1 .. 4 ms)" in text
    r = subprocess.run([str(SIL), "--replay", "/dev/null", "--plant", str(p)], capture_output=True, text=True)
    assert "empty file" in r.stderr  # the plant file loaded; the log is what it refuses
