"""The cost levers of one tuning run (docs/notes/tuning_cost.md): CPU of the tuner and of its
runner processes, evaluations, aborts, runner runs and control steps, the J reached.

    nice -n 10 .venv/bin/python scripts/tuning_levers.py CONDITION CONTROLLER MODE [PER_PARAM [SEED]]

Appends one JSON line to build/meas/levers.jsonl and prints it."""
import json
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from assg_tools import silrun, study, tune  # noqa: E402

root = silrun.repo_root()
binary = root / "build/host/assg_sil"
cond, ctl, mode = sys.argv[1], sys.argv[2], sys.argv[3]
per_param = int(sys.argv[4]) if len(sys.argv) > 4 else tune.BUDGET_PER_PARAM
seed = int(sys.argv[5]) if len(sys.argv) > 5 else 1
out = root / "build/meas/lev" / f"{cond}_{ctl}_{mode}_{per_param}_{seed}"
cfg = study.Config()
tunes, _ = study.condition_files(root, out, cond, cfg)
modes = {"old": dict(search="cma", checks="every"), "final": dict(search="cma", checks="final"),
         "final_abort2": dict(search="cma", checks="final", abort_factor=2.0),
         "final_abort1.5": dict(search="cma", checks="final", abort_factor=1.5),
         "ipop": dict(search="ipop", checks="final"),
         "ipop_abort2": dict(search="ipop", checks="final", abort_factor=2.0),
         "ipop_improving": dict(search="ipop", checks="improving"),
         "ipop_improving_abort2": dict(search="ipop", checks="improving", abort_factor=2.0),
         "ipop_every": dict(search="ipop", checks="every"),
         "cma_improving": dict(search="cma", checks="improving"),
         "cma_improving_abort2": dict(search="cma", checks="improving", abort_factor=2.0)}


def cpu():
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime, b.ru_utime + b.ru_stime


c0 = cpu()
t0 = time.perf_counter()
res = tune.tune_controller(ctl, binary=binary, root=root, init_file=root / "params" / f"ctl_{ctl}.ini",
                           plant_file=root / tune.DEFAULT_PLANT, seed=seed, workers=1, scenarios=[str(p) for p in tunes],
                           plants=study.tuning_plants(cond, root / tune.DEFAULT_PLANT), map_fn=tune.thread_map(1),
                           derived_dir=out / "derived", budget_per_param=per_param, log=lambda m: None, **modes[mode])
c1 = cpu()
wall = time.perf_counter() - t0
row = {"cond": cond, "ctl": ctl, "mode": mode, "per_param": per_param, "seed": seed, "J_mm": res["J_tuned_m"] * 1e3,
       "J_search_mm": res["J_search_m"] * 1e3, "evals": res["evaluations"], "aborted": res["aborted_evaluations"], "checked": res.get("checked_evaluations"),
       "sil_runs": res["sil_runs"], "sil_steps": res["sil_steps"], "final_steps": res["sil_steps_finalists"],
       "py_cpu_s": c1[0] - c0[0], "sil_cpu_s": c1[1] - c0[1], "wall_s": wall, "stop": res["stop"],
       "restarts": res["restarts"], "polish_gain_rel": res["polish_gain_rel"], "origin": res["best_origin"]}
print(json.dumps(row), flush=True)
(root / "build/meas").mkdir(parents=True, exist_ok=True)
with open(root / "build/meas/levers.jsonl", "a") as f:
    f.write(json.dumps(row) + "\n")
