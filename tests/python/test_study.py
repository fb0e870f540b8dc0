"""The study machinery end to end on the small configuration (2 conditions, PID and
ASSG, 2 seeds, tiny budgets, 3 s scenarios): the outputs have exactly the documented
columns, the nesting order J(ASSG) <= J(PID) holds on what the study writes wherever the
gate let the nested point through, every file written passes the acceptance gate again,
study.md's convergence verdicts follow from the seeds' J and the Powell check, and a run
on a real Dask scheduler with two worker processes (loopback) gives the same numbers as
the LocalCluster run.  Dask is pinned: without it these tests fail, they do not skip."""
import csv
import json
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
DASK = Path(sys.executable).with_name("dask")
# slow: a small study, twice (about 45 s); make check leaves it to make test
pytestmark = [pytest.mark.needs_build(str(SIL), "sil-bin"),
              pytest.mark.needs_build(str(SIL.parent / "assg_sil-fixed"), "sil-bin"), pytest.mark.slow]
sys.path.insert(0, str(ROOT / "tools"))
from assg_tools import results_check, study  # noqa: E402

ENV = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))


def run_study(out, *extra):
    r = subprocess.run([sys.executable, "-m", "assg_tools.study", "--small", "--bin", str(SIL), "--out", str(out),
                        *extra], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp("study-local")
    log = run_study(out, "--cache", str(out / "cache"))
    return out, log


def cell_counts(log):
    """(cached, computed) from the study's last count line."""
    m = re.findall(r"^study \S+: cells (\d+) from the cache, (\d+) computed$", log, re.M)
    assert len(m) == 1, log
    return tuple(map(int, m[0]))


N_CELLS = len(study.SMALL["conditions"]) * len(study.SMALL["controllers"]) * len(study.SMALL["seeds"])


def values(out):
    return {str(pf.relative_to(out)): study.tune.read_ini_flat(pf) for pf in sorted((out / "params").glob("*/*/*.ini"))}


def test_a_second_run_takes_every_cell_from_the_cache(local, tmp_path):
    """Issue 19, item 6: a re-run computes nothing (and writes the same results)."""
    out, log = local
    assert cell_counts(log) == (0, N_CELLS)
    again = tmp_path / "again"
    log2 = run_study(again, "--cache", str(out / "cache"))
    assert f"{N_CELLS} cells (conditions x controllers x seeds): {N_CELLS} in the cache" in log2
    assert cell_counts(log2) == (N_CELLS, 0)
    assert " tuned " not in log2 and sum(" cached " in line for line in log2.splitlines()) == N_CELLS
    assert f"{N_CELLS} files polished by Powell ({N_CELLS} from the cache)" in log2  # the checks too
    for name in ("study.csv", "study_tuning.csv", "ablation.csv", "study_bounds.csv"):
        assert rows(again / name) == rows(out / name), name
    assert values(again) == values(out)


def test_a_touched_condition_recomputes_exactly_its_cells(local, tmp_path):
    """A changed input recomputes the cells it decides and no other: the condition file of
    delay_10ms touched (a comment appended), nominal's cells come from the cache."""
    out, _ = local
    conds = tmp_path / "conditions"
    shutil.copytree(ROOT / study.STUDY_DIR, conds)
    with open(conds / "delay_10ms.ini", "a", encoding="utf-8") as f:
        f.write("; touched\n")
    cache = tmp_path / "cache"
    shutil.copytree(out / "cache", cache)
    touched = tmp_path / "touched"
    log = run_study(touched, "--cache", str(cache), "--study-dir", str(conds))
    per_cond = N_CELLS // len(study.SMALL["conditions"])
    assert cell_counts(log) == (N_CELLS - per_cond, per_cond)
    for c in study.SMALL["controllers"]:
        for seed in study.SMALL["seeds"]:
            assert f"cached nominal/{c}/seed{seed}:" in log and f"tuned delay_10ms/{c}/seed{seed}:" in log, log
    nominal = lambda rs: [r for r in rs if r["condition"] == "nominal"]  # noqa: E731
    assert nominal(rows(touched / "study.csv")) == nominal(rows(out / "study.csv"))
    # a comment changes no run: the recomputed cells tune to the same files
    assert values(touched) == values(out)


def test_outputs_have_the_documented_columns_and_rows(local):
    out, log = local
    with open(out / "study.csv") as f:
        assert f.readline().strip() == ("condition,trajectory,controller,build,seed,rmse_m,are_pct,max_abs_err_m,"
                                        "energy_j,u_hf_rms_rpm")
    with open(out / "study_tuning.csv") as f:
        assert f.readline().strip() == "condition,controller,seed,J,evaluations,seconds"
    with open(out / "ablation.csv") as f:
        assert f.readline().strip() == "condition,trajectory,variant,rmse_m"
    s = rows(out / "study.csv")
    small = study.SMALL
    n = len(small["conditions"]) * len(small["controllers"]) * len(small["seeds"]) * 2 * 2
    assert len(s) == n and all(float(r["rmse_m"]) > 0 for r in s)
    t = rows(out / "study_tuning.csv")
    assert len(t) == len(small["conditions"]) * len(small["controllers"]) * len(small["seeds"])
    assert all(int(r["evaluations"]) > 0 for r in t)
    a = rows(out / "ablation.csv")
    assert {r["variant"] for r in a} == set(study.ABLATIONS)
    assert (out / "study.md").read_text().startswith("# The controller study")
    assert (out / "study_rmse.png").stat().st_size > 1000
    # a progress line per tuning run
    assert sum(" tuned " in line for line in log.splitlines()) == len(t)
    assert re.search(r"^\[  1/8\] tuned .*; \d+ s elapsed$", log, re.M), log


def test_nesting_order_holds_on_what_the_study_writes(local):
    out, _ = local
    t = {(r["condition"], r["controller"], r["seed"]): float(r["J"]) for r in rows(out / "study_tuning.csv")}
    js = json.loads((out / "study_tuning.json").read_text())
    checked = 0
    for (cond, c, seed), j in t.items():
        away = {r["finalist"] for r in js[f"{cond}/{c}/seed{seed}"]["gate_rejected"]}
        for small in study.tune.NESTS[c]:
            if (cond, small, seed) in t and f"candidate nested_{small}" not in away:
                tol = study.NEST_TOL[(c, small)]
                assert j <= t[(cond, small, seed)] * (1 + tol), (cond, c, small, seed)
                checked += 1
    assert checked >= 4
    # and a tuning run is never worse than the incumbent file or its nested candidates (exactly),
    # except those the acceptance gate turned away
    js = json.loads((out / "study_tuning.json").read_text())
    for k, v in js.items():
        away = {r["finalist"] for r in v["gate_rejected"]}
        passed = [j for name, j in v["candidates_j_m"].items() if f"candidate {name}" not in away]
        assert passed, k
        assert v["J_tuned_m"] <= min(passed) * (1 + 1e-12), k


def test_every_written_file_passes_the_gate_again(local):
    out, _ = local
    plant = ROOT / study.tune.DEFAULT_PLANT
    checked = 0
    for pf in sorted((out / "params").glob("*/seed*/ctl_*.ini")):
        cond, c = pf.parts[-3], pf.stem[len("ctl_"):]
        tunes, _ = study.condition_files(ROOT, out, cond, study.Config(duration_s=study.SMALL["duration_s"]))
        gate = study.gate_for(SIL, ROOT, c, cond, study.gate_files(ROOT, out, cond, study.SMALL["duration_s"]),
                              plant, out / "derived-check")
        obj = study.tune.Objective(SIL, c, pf, ROOT, scenarios=[str(p) for p in tunes],
                                   plants=study.tuning_plants(cond, plant), derived_dir=out / "derived-check")
        _, own = obj.evaluate({}, workers=2, checks=False)
        v = gate.check({}, pf, own)
        assert v["passed"], (pf, v["reasons"])
        checked += 1
    assert checked == len(study.SMALL["conditions"]) * len(study.SMALL["controllers"]) * len(study.SMALL["seeds"])


def test_the_convergence_verdicts_follow_from_the_seeds_and_the_powell_check(local):
    out, _ = local
    md = (out / "study.md").read_text()
    table = md.split("## Convergence of the tuning", 1)[1].split("\n## ", 1)[0]
    js = json.loads((out / "study_tuning.json").read_text())
    seen = 0
    for line in table.splitlines():
        cells = [x.strip() for x in line.strip("|").split("|")]
        if len(cells) != 11 or cells[0] in ("condition", "---"):
            continue
        cond, label = cells[0], cells[1]
        c = {v: k for k, v in study.LABEL.items()}[label]
        j = [v["J_tuned_m"] for k, v in js.items() if k.startswith(f"{cond}/{c}/")]
        spread = (max(j) - min(j)) / min(j)
        gains = [v["convergence_check"]["gain_rel"] for k, v in js.items() if k.startswith(f"{cond}/{c}/")
                 and v.get("convergence_check")]
        ok = spread <= study.AGREE_REL and all(g <= study.CHECK_GOAL_REL for g in gains)
        assert cells[-1] == ("converged" if ok else "**not converged**"), line
        assert cells[3] == f"{100 * spread:.2f} %", line
        seen += 1
    assert seen == len(study.SMALL["conditions"]) * len(study.SMALL["controllers"])
    # the small budget converges the nominal PID (both seeds end on the same point)
    assert "| nominal | PID |" in table and [ln for ln in table.splitlines()
                                             if ln.startswith("| nominal | PID |")][0].endswith("| converged |")


def test_dask_is_installed():
    """requirements.txt pins dask[distributed]: a missing one is a broken environment, not a skip."""
    import dask.distributed  # noqa: F401

    assert DASK.exists(), f"{DASK}: the dask command line is missing (make deps)"


def test_eq21_bound_times_are_reported(local):
    out, _ = local
    b = rows(out / "study_bounds.csv")
    assert b and all(0.0 <= float(r["ki_at_max_s"]) <= 3.0 for r in b)
    assert "eq. 21 in practice" in (out / "study.md").read_text()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dask_scheduler_with_two_workers_gives_the_same_numbers(local, tmp_path):
    out_local, _ = local
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker1", "worker2")]
    try:
        procs.append(subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT, env=ENV))
        for i in (1, 2):
            procs.append(subprocess.Popen([str(DASK), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                           "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"],
                                          stdout=logs[i], stderr=subprocess.STDOUT, env=ENV, cwd=ROOT))
        from dask.distributed import Client

        with Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
            assert len(c.scheduler_info()["workers"]) == 2
        out = tmp_path / "study-dask"
        run_study(out, "--scheduler", addr, "--cache", str(tmp_path / "cache"))
        assert addr in (out / "study.md").read_text()
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs:
            f.close()
    for name in ("study.csv", "ablation.csv", "study_bounds.csv"):
        assert rows(out / name) == rows(out_local / name), name
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]  # noqa: E731
    assert strip(rows(out / "study_tuning.csv")) == strip(rows(out_local / "study_tuning.csv"))


def test_the_outputs_of_one_run_agree_with_each_other(local):
    """Every output of the run describes the same files (issue 19, item 7, for what a study writes):
    the J in each tuned file's header, study_tuning.json, study_tuning.csv and study.md's
    convergence table; study.csv evaluates exactly those files, study_bounds.csv has ASSG's rows;
    the manifest gives the sha256 of every file and the run that study.md and each tuned file
    quote (results_check.check_study, which the committed results are checked with too)."""
    out, _ = local
    assert results_check.check_study(out) == []
    man = json.loads((out / study.MANIFEST).read_text())
    assert len(man["cells"]) == N_CELLS and all(len(k) == 64 for k in man["cells"].values())
    assert {f for f in man["files"] if f.startswith("params/")} == {
        str(p.relative_to(out)) for p in (out / "params").glob("*/seed*/ctl_*.ini")}
