"""Issue 26: the tuner, the report and the sweep say only what is true.

- the tuner never writes a file that does not give its J (the incumbent file winning
  included), never reports success when no candidate ran, and says why runs failed;
- the report's tuning section describes the parameter files it evaluated, or says it
  does not;
- the sweep refuses a bad plant file with a message, runs on the plant it is given and
  names the folders it wrote."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import ini_text, sil_report, tune  # noqa: E402

SIL = ROOT / "build" / "host" / "assg_sil"
PLANT = ROOT / "params" / "eha_default.ini"

pytestmark = pytest.mark.needs_build(str(SIL), "sil-bin")


def tool(module, *args):
    return subprocess.run([sys.executable, "-m", f"assg_tools.{module}", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600, env={"PYTHONPATH": str(ROOT / "tools"),
                                                                            "PATH": "/usr/bin:/bin"})


def plant_with(tmp_path, name, **values):
    text = PLANT.read_text()
    cp = ini_text.read_ini(PLANT)
    sets = {}
    for key, v in values.items():
        sec = next(s for s, kv in cp.items() if key in kv)
        sets.setdefault(sec, {})[key] = v
    p = tmp_path / name
    p.write_text(ini_text.set_keys(text, sets))
    return p


def test_the_file_written_gives_the_j_of_the_search_when_the_incumbent_file_wins(tmp_path):
    # a stiffer oil and a slower motor move ASSG's gain-margin bounds; with a budget below one CMA-ES
    # generation the initial file wins, and its J was computed with the new bounds: the old tuner
    # wrote no keys, then found "the written file gives J = 0.00191 m, the search 0.0019 m" (exit 1)
    plant = plant_with(tmp_path, "p.ini", bulk_modulus_pa="2e9", time_constant_s="0.02")
    out = tmp_path / "out"
    r = tool("tune", "--bin", SIL, "--budget", 2, "--controllers", "assg", "--plant", plant, "--init",
             ROOT / "params", "--out", out, "--results", out)
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "tuning.json").read_text())["controllers"]["assg"]
    assert rec["best_origin"] == "initial_file"
    assert rec["J_written_file_m"] == rec["J_tuned_m"]
    # the bounds J used are in the file, and the record names every tuned parameter
    assert {"adapt.kp_max", "adapt.ki_max", "adapt.kd_max"} <= set(rec["written"])
    written = tune.read_ini_flat(out / "ctl_assg.ini")
    assert all(written[k] == v for k, v in rec["written"].items())
    assert set(rec["tuned"]) == {d.key for d in tune.spaces_for(plant)["assg"]}
    header = (out / "ctl_assg.ini").read_text()
    assert "; tune: tuned keys: pid.kp" in header
    assert not list(out.glob(".ctl_*"))  # no temporary file left


def test_the_tuner_fails_and_says_why_when_no_candidate_runs(tmp_path):
    # a 0.3 m stroke: every tuning reference leaves it, so every run fails; the old tuner gave every
    # candidate J = 10 m, exited 0 and rewrote the output file
    plant = plant_with(tmp_path, "p.ini", stroke_m="0.3")
    out = tmp_path / "out"
    out.mkdir()
    before = "; a file the tuner must leave alone\n"
    (out / "ctl_pid.ini").write_text(before)
    r = tool("tune", "--bin", SIL, "--budget", 2, "--controllers", "pid", "--plant", plant, "--init",
             ROOT / "params", "--out", out, "--results", out)
    assert r.returncode != 0
    assert "every run of every candidate failed" in r.stderr
    # the runner's own first error line
    assert "[trajectory] shape: the reference spans" in r.stderr and "outside the 0.3 m stroke" in r.stderr
    assert (out / "ctl_pid.ini").read_text() == before
    assert not (out / "tuning.json").exists()


def test_a_failed_run_records_the_runners_reason():
    err = tune.SilError("the SIL runner exited with status 1 (pid, x.ini)", ["assg_sil"], 1,
                        "assg_sil: x.ini:3: [scenario] duration_s: missing (required)\nmore\n")
    j, info = tune.Objective.combine([err])
    assert j == tune.FAIL_RMSE_M
    assert info[0]["error"] == "assg_sil: x.ini:3: [scenario] duration_s: missing (required)"


def _tuning_record(tmp_path, params_dir, when="2026-01-01 00:00 UTC"):
    """A tuning.json whose PID entry describes params_dir/ctl_pid.ini, and whose other entries do not."""
    pid = tune.read_ini_flat(params_dir / "ctl_pid.ini")
    rec = {"controllers": {
        "pid": {"written": {}, "tuned": {k: pid[k] for k in ("pid.kp", "pid.ki", "pid.kd")}, "written_at": when,
                "space": [{"key": "pid.kp"}, {"key": "pid.ki"}, {"key": "pid.kd"}], "budget": 7, "seed": 5,
                "evaluations": 9, "J_initial_file_m": 1e-3, "J_tuned_m": 1e-3, "J_fixed_m": 1e-3},
        "fpid": {"written": {"pid.kp": 123.0}, "tuned": {}, "written_at": when, "budget": 7},
    }}
    p = tmp_path / "tuning.json"
    p.write_text(json.dumps(rec))
    return p


def test_the_report_describes_the_tuning_of_the_files_it_evaluated(tmp_path):
    params = tmp_path / "params"
    params.mkdir()
    for c in tune.CONTROLLERS:
        text = (ROOT / "params" / f"ctl_{c}.ini").read_text()
        (params / f"ctl_{c}.ini").write_text(text.replace(
            text[text.index("; tune: written by"):].splitlines()[0],
            "; tune: written by the tuner (python -m assg_tools.tune, make tune) on 2026-01-01 00:00 UTC"))
    tj = _tuning_record(tmp_path, params)
    got = sil_report.read_tuning(tj, params)
    assert "not_this_file" not in got["pid"]
    assert "other values (pid.kp)" in got["fpid"]["not_this_file"]
    md = sil_report.render_markdown([], tuning=got, tuning_source=str(tj))
    assert f"## Tuning ({tj})" in md
    assert "| PID | 3 | 7 | 5 | 9 |" in md  # the number of parameters of the search space
    assert "| FPID | another file: ctl_fpid.ini has other values (pid.kp)" in md
    # a record of another day does not describe these files
    other = sil_report.read_tuning(_tuning_record(tmp_path, params, "2025-01-01 00:00 UTC"), params)
    assert "was written on 2026-01-01 00:00 UTC, this record on 2025-01-01 00:00 UTC" in other["pid"]["not_this_file"]


@pytest.mark.slow
def test_the_report_reads_the_tuning_it_is_given_not_one_in_its_output(tmp_path):
    params = tmp_path / "params"
    params.mkdir()
    for c in tune.CONTROLLERS:
        (params / f"ctl_{c}.ini").write_text((ROOT / "params" / f"ctl_{c}.ini").read_text())
    out = tmp_path / "out"
    out.mkdir()
    (out / "tuning.json").write_text(json.dumps({"controllers": {"pid": {"budget": 99999}}}))
    tj = _tuning_record(tmp_path, params, when=sil_report._written_on(params / "ctl_pid.ini"))
    r = tool("sil_report", "--bin", SIL, "--out", out, "--params-dir", params, "--tuning", tj, "--no-plots")
    assert r.returncode == 0, r.stderr
    md = (out / "table4.md").read_text()
    assert f"## Tuning ({tj})" in md and "| PID | 3 | 7 |" in md and "99999" not in md


def test_the_sweep_refuses_a_plant_file_without_a_key(tmp_path):
    bad = tmp_path / "p.ini"
    bad.write_text("\n".join(line for line in PLANT.read_text().splitlines() if not line.startswith("mass_kg")))
    r = tool("sweep", "--bin", SIL, "--n", 1, "--plant", bad, "--out", tmp_path / "o")
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and "[mechanics] mass_kg: missing" in r.stderr, r.stderr


@pytest.mark.slow
def test_the_sweep_names_its_output_and_runs_on_its_plant(tmp_path):
    # a plant whose 0.2 m stroke every sweep reference (0.25 m +- A) leaves: every run fails, so the runs used it
    out = tmp_path / "o"
    r = tool("sweep", "--bin", SIL, "--n", 1, "--duration-max", 4, "--out", out)
    assert r.returncode == 0, r.stderr
    md = (out / "sweep.md").read_text()
    assert "results/sweep/" not in md and f"{out / 'sweep'}/" in md
    short = plant_with(tmp_path, "short.ini", stroke_m="0.2")
    r = tool("sweep", "--bin", SIL, "--n", 1, "--duration-max", 4, "--out", out, "--plant", short)
    assert r.returncode == 0, r.stderr
    rows = (out / "sweep.csv").read_text().splitlines()
    assert rows[1].count("failed") == 4, rows


def test_every_committed_ini_file_follows_the_readers_rules():
    # the scenario copies of the study (results/scenarios/*/derived) had a second [plant] section
    files = subprocess.run(["git", "ls-files", "scenarios/*.ini", "params/*.ini", "results/*.ini",
                            "tests/fuzz/corpus-ini/*.ini"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    assert len(files) > 50
    for f in files:
        ini_text.read_ini(ROOT / f)


def test_tuning_plant_overrides_go_into_the_scenarios_own_plant_section(tmp_path):
    scen = ROOT / "scenarios" / "tune_multisine.ini"
    own = tmp_path / "own.ini"
    own.write_text(scen.read_text() + "[plant]\nmechanics.viscous_friction_n_per_m_per_s = 100\n")
    half = tune.TunePlant("half", {"solver.substep_max_s": 0.0005}, "why")
    out = tune.scenario_on_plant(own, half, tmp_path / "d")
    cp = ini_text.read_ini(out)
    assert cp["plant"] == {"mechanics.viscous_friction_n_per_m_per_s": "100", "solver.substep_max_s": "0.0005"}
    r = subprocess.run([str(SIL), "--scenario", str(out), "--controller", "pid"], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    # a key both set is an error, not a silent choice
    with pytest.raises(ValueError, match="viscous_friction"):
        tune.scenario_on_plant(own, tune.TunePlant("x", {"mechanics.viscous_friction_n_per_m_per_s": 1.0}),
                               tmp_path / "d")
