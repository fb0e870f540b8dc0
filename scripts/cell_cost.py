"""Where the CPU of one study cell goes (docs/notes/tuning_cost.md, "Cost per cell"): one tuning
cell (condition x controller x seed) as `make study` runs it (the condition's tuning plants and
acceptance gate, then the study's Powell convergence check), serially in this process, with the
CPU of every runner process (getrusage of the children, one at a time) and of the Python side
attributed to what it was for:

- tuning runs: the scenario x plant runs of J;  tuning checks: the half-sub-step and fixed-build
  runs of the candidates that beat the incumbent;  gate: the acceptance gate's runs;
  powell: the convergence check's runs;
- python: the tuner's own CPU, of which bounds: ASSG's adaptation bounds (Objective.assg_bounds).

    nice -n 10 .venv/bin/python scripts/cell_cost.py CONDITION CONTROLLER [PER_PARAM [SEED [CHECK_PER_PARAM]]]

CPU seconds, not wall clock (the machine is shared).  Appends one JSON line to
build/meas/cell_cost.jsonl and prints it."""
import json
import resource
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from assg_tools import silrun, study, tune  # noqa: E402

root = silrun.repo_root()
binary = root / "build/host/assg_sil"
cond, ctl = sys.argv[1], sys.argv[2]
per_param = int(sys.argv[3]) if len(sys.argv) > 3 else tune.BUDGET_PER_PARAM
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 1
check_pp = int(sys.argv[5]) if len(sys.argv) > 5 else study.CHECK_PER_PARAM
out = root / "build/meas/cell" / f"{cond}_{ctl}_{per_param}_{seed}"
phase = ["tuning"]
cpu = defaultdict(float)
runs = defaultdict(int)
steps = defaultdict(int)

_run = silrun.run


def children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(binary_, scenario, controller, **kw):
    kind = phase[-1]
    if kind == "tuning" and (kw.get("fixed") or "half-substep" in Path(scenario).name):
        kind = "tuning checks"
    c0 = children()
    try:
        res = _run(binary_, scenario, controller, **kw)
    finally:
        cpu[kind] += children() - c0
        runs[kind] += 1
    steps[kind] += int(res.get("steps_run", res.get("steps", 0)))
    return res


def in_phase(name, fn):
    def wrapped(*a, **kw):
        phase.append(name)
        try:
            return fn(*a, **kw)
        finally:
            phase.pop()
    return wrapped


_bounds = tune.Objective.assg_bounds


def assg_bounds(self, cand):
    t0 = time.process_time()
    try:
        return _bounds(self, cand)
    finally:
        cpu["python: bounds"] += time.process_time() - t0
        runs["python: bounds"] += 1


silrun.run = run
tune.Gate.check = in_phase("gate", tune.Gate.check)
tune.Objective.assg_bounds = assg_bounds

cfg = study.Config()
plant = root / tune.DEFAULT_PLANT
tunes, _ = study.condition_files(root, out, cond, cfg)
gates = study.gate_files(root, out, cond)
p0 = time.process_time()
w0 = time.perf_counter()
res = study.tune_cell(binary, root, out, cond, ctl, seed, tunes, gates, plant, {}, per_param, None, tune.thread_map(1))
pf = out / "ctl.ini"
pf.write_text(res["params_text"], encoding="utf-8")
phase.append("powell")
obj = tune.Objective(binary, ctl, pf, root, scenarios=[str(p) for p in tunes], plant_file=plant,
                     plants=study.tuning_plants(cond, plant), derived_dir=out / "derived")
n = check_pp * len(tune.SPACES[ctl])
chk = tune.convergence_check(ctl, obj, tune.read_ini_flat(pf), n, tune.thread_map(1), plant)
phase.pop()
py = time.process_time() - p0
row = {"cond": cond, "ctl": ctl, "per_param": per_param, "seed": seed, "check_per_param": check_pp,
       "dim": len(tune.SPACES[ctl]), "evaluations": res["evaluations"], "aborted": res.get("aborted_evaluations"),
       "checked": res.get("checked_evaluations"), "powell_evaluations": chk["evaluations"],
       "J_mm": res["J_tuned_m"] * 1e3, "stop": res.get("stop"),
       "cpu_s": {k: round(v, 3) for k, v in sorted(cpu.items())}, "runs": dict(sorted(runs.items())),
       "steps": dict(sorted(steps.items())), "python_cpu_s": round(py, 3),
       "total_cpu_s": round(py + sum(v for k, v in cpu.items() if not k.startswith("python")), 3),
       "wall_s": round(time.perf_counter() - w0, 1)}
print(json.dumps(row), flush=True)
(root / "build/meas").mkdir(parents=True, exist_ok=True)
with open(root / "build/meas/cell_cost.jsonl", "a") as f:
    f.write(json.dumps(row) + "\n")
