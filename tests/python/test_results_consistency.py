"""The committed results describe the committed files, and each other (issue 19, item 7).

Fast: it reads results/ and params/, and runs the committed parameter files once on the
evaluation scenarios (float build, 8 runs) to see that table4.csv's RMSE are theirs.  The
checks are tools/assg_tools/results_check.py's (also `python -m assg_tools.results_check`).

A generated file known to be stale is listed in results/stale.json with its reason; for it the
test asserts that the check does find it inconsistent, so a mark cannot outlive its problem
(regenerate the file and remove the mark)."""
import json
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import results_check, tune  # noqa: E402

RESULTS = ROOT / "results"
PARAMS = ROOT / "params"
SIL = ROOT / "build" / "host" / "assg_sil"
MARKS = results_check.stale_marks(RESULTS)


def judge(name, problems):
    if name in MARKS:
        assert problems, f"results/stale.json marks {name} stale ({MARKS[name]}), but it agrees: remove the mark"
    else:
        assert not problems, "\n".join(problems)


def test_the_stale_marks_name_known_checks_and_say_why():
    assert set(MARKS) <= {"tuning.json", "table4", "study", "params"}
    assert all(isinstance(v, str) and len(v) > 40 for v in MARKS.values())


def test_tuning_json_describes_the_committed_parameter_files():
    judge("tuning.json", results_check.check_tuning_record(RESULTS / "tuning.json", PARAMS, ROOT))


@pytest.mark.needs_build(str(SIL), "sil-bin")
def test_table4_describes_the_committed_parameter_files():
    judge("table4", results_check.check_table4(RESULTS, PARAMS, ROOT, SIL))


def test_the_committed_study_files_agree_with_each_other():
    judge("study", results_check.check_study(RESULTS))


def test_the_committed_parameter_files_are_the_studys_nominal_best():
    judge("params", results_check.check_params_source(RESULTS, PARAMS))


def test_the_tuning_check_finds_a_record_of_another_file(tmp_path):
    """The check can fail: a record whose ASSG is the committed file's but quotes another GM0, and
    one with a parameter fewer than the schema's, are each found."""
    rec = {"controllers": {"assg": {
        "written": {k: v for k, v in tune.read_ini_flat(PARAMS / "ctl_assg.ini").items()},
        "tuned": {d.key: d.x0 for d in tune.SPACES["assg"]}, "J_tuned_m": 1.0, "gain_margin_db": 23.77,
        "objective": {"plants": [{"overrides": {}}]}, "run_id": "x", "inputs_sha256": "y"}}}
    (tmp_path / "tuning.json").write_text(json.dumps(rec))
    p = results_check.check_tuning_record(tmp_path / "tuning.json", PARAMS, ROOT)
    assert any("GM0 23.77 dB in the record" in x for x in p), p
    del rec["controllers"]["assg"]["tuned"]["pid.kp"]
    (tmp_path / "tuning.json").write_text(json.dumps(rec))
    p = results_check.check_tuning_record(tmp_path / "tuning.json", PARAMS, ROOT)
    assert any(f"the schema's assg has {len(tune.SPACES['assg'])}" in x for x in p), p


def test_the_study_check_finds_a_file_of_another_run(tmp_path):
    """A tuned file edited after the run (its J changed) is found, by its header and by the manifest."""
    out = tmp_path / "r"
    for f in ("study_tuning.json", "study_tuning.csv", "study.csv", "study_bounds.csv", "study.md"):
        shutil.copy(RESULTS / f, out / f if out.exists() else (out.mkdir() or out / f))
    shutil.copytree(RESULTS / "params", out / "params")
    assert not [p for p in results_check.check_study(out) if "manifest" not in p]
    pf = sorted((out / "params").glob("*/seed*/ctl_pid.ini"))[0]
    pf.write_text(pf.read_text().replace("; tune: J = ", "; tune: J = 9", 1))
    assert any(str(pf.parent.name) in x and "header" in x for x in results_check.check_study(out))
    # a committed file that is not the study's nominal best is found
    (out / "p").mkdir()
    shutil.copy(PARAMS / "ctl_pid.ini", out / "p" / "ctl_pid.ini")
    assert results_check.check_params_source(out, out / "p") == []
    shutil.copy(out / "params" / "delay_10ms" / "seed1" / "ctl_pid.ini", out / "p" / "ctl_pid.ini")
    assert results_check.check_params_source(out, out / "p") == [
        "ctl_pid.ini: not the study's nominal file of the lowest J (nominal/pid/seed1, nominal/pid/seed2, "
        "nominal/pid/seed3)"]
