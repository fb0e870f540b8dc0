"""The study machinery end to end on the small configuration (2 conditions, PID and
ASSG, 2 seeds, tiny budgets, 3 s scenarios): the outputs have exactly the documented
columns, the nesting order J(ASSG) <= J(PID) holds on what the study writes, and a run
on a real Dask scheduler with two worker processes (loopback) gives the same numbers as
the LocalCluster run."""
import csv
import json
import os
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
from assg_tools import study  # noqa: E402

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
    log = run_study(out)
    return out, log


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


def test_nesting_order_holds_on_what_the_study_writes(local):
    out, _ = local
    t = {(r["condition"], r["controller"], r["seed"]): float(r["J"]) for r in rows(out / "study_tuning.csv")}
    checked = 0
    for (cond, c, seed), j in t.items():
        for small in study.tune.NESTS[c]:
            if (cond, small, seed) in t:
                tol = study.NEST_TOL[(c, small)]
                assert j <= t[(cond, small, seed)] * (1 + tol), (cond, c, small, seed)
                checked += 1
    assert checked >= 4
    # and a tuning run is never worse than the incumbent file or its nested candidates (exactly)
    js = json.loads((out / "study_tuning.json").read_text())
    for k, v in js.items():
        assert v["J_tuned_m"] <= min(v["candidates_j_m"].values()) * (1 + 1e-12), k


def test_eq21_bound_times_are_reported(local):
    out, _ = local
    b = rows(out / "study_bounds.csv")
    assert b and all(0.0 <= float(r["ki_at_max_s"]) <= 3.0 for r in b)
    assert "eq. 21 in practice" in (out / "study.md").read_text()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(not DASK.exists(), reason="the dask command line is not installed")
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
        run_study(out, "--scheduler", addr)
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
