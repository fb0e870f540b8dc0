"""The controller study (`make study`; docs/sil.md, "The study").

    python -m assg_tools.study --bin build/host/assg_sil --out results [--small] [--scheduler tcp://HOST:8786]

For every condition (scenarios/study/<condition>.ini, appended to each base scenario),
every seed and every controller, in the order PID, FPID, SMCPID, ASSG, the tuner
(tune.tune_controller: CMA-ES from the best of the incumbent file, the hand-set start
and the nested points of the simpler controllers of the same condition and seed) tunes
on the condition's tuning scenarios; the tuned files are then evaluated on the
condition's sine and trapezoid in both builds, and ASSG's best seed is ablated.

Evaluations run on Dask distributed: a LocalCluster of --workers single-threaded worker
processes by default, or the scheduler given with --scheduler (the workers must see the
repository and the build at the same path).  Every tuning run is deterministic, so the
numbers do not depend on the number of workers or the scheduler.

Outputs (in --out): study.csv, study_tuning.csv, ablation.csv, study_bounds.csv,
study.md, study_rmse.png and params/<condition>/seed<k>/ctl_<controller>.ini.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as _dt
import json
import math
import statistics
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from . import ini_text, linear, provenance, silrun, tune

STUDY_DIR = "scenarios/study"
CONDITIONS = ("nominal", "delay_5ms", "delay_10ms", "mismatch", "drift", "paper_like")
EVAL = {"sine": "scenarios/sine.ini", "trapezoid": "scenarios/trapezoid.ini"}
SEEDS = (1, 2, 3, 4, 5)
#: the small configuration (tests): 2 conditions, 2 controllers, 2 seeds, tiny budgets, 3 s scenarios
SMALL = {"conditions": ("nominal", "delay_10ms"), "controllers": ("pid", "assg"), "seeds": (1, 2),
         "budget": 24, "duration_s": 3.0, "check_per_param": 1}
ABLATIONS = ("tuned", "no_compensation", "frozen_gains", "no_prediction")
#: the report's names of the controllers (data: a controller without an entry is named in capitals)
LABEL = {"pid": "PID", "fpid": "FPID", "smcpid": "SMCPID", "assg": "ASSG", "pid_ff": "PID+FF", "assg_ff": "ASSG+FF",
         "adrc": "ADRC", "smithpid": "Smith PID"}
#: how closely a nested point reproduces the smaller controller (tune.nested_point,
#: tests/python/test_tune_nested.py): FPID contains PID and ASSG contains SMCPID exactly.
#: SMCPID contains PID only up to rounding: the PID integrates ki e, SMCPID integrates e and
#: multiplies by ki (eq. 16), equal in exact arithmetic; in float the difference grows in the
#: loop's limit cycles (1e-4 in J on the nominal tuning scenarios, 2.7e-4 measured with a
#: 10 ms sensor delay).  Checked: J(big) <= J(small) (1 + tol).
NEST_TOL = {("assg", "smcpid"): 1e-12, ("assg", "pid"): 1e-3, ("smcpid", "pid"): 1e-3, ("fpid", "pid"): 1e-12}
#: a nesting of tune.NESTS without an entry in NEST_TOL: exact (the feedforward forms with k_v = k_a = 0
#: are their base controllers bit for bit)
NEST_TOL_EXACT = 1e-12


#: seeds whose final J differ by more than this (relative to the best) do not agree: the cell's
#: budget is raised (RAISE_FACTOR, up to RAISES times) and a cell that still does not agree is
#: marked "not converged" in study.md
AGREE_REL = 0.01
RAISE_FACTOR = 2
RAISES = 1
#: the study's own convergence check: bounded Powell from each final file, this many evaluations
#: of J per tuned parameter; goal: it gains at most CHECK_GOAL_REL
CHECK_PER_PARAM = 10
CHECK_GOAL_REL = 0.01


@dataclass(frozen=True)
class Config:
    conditions: tuple[str, ...] = CONDITIONS
    controllers: tuple[str, ...] = field(default_factory=lambda: study_controllers())
    seeds: tuple[int, ...] = SEEDS
    budget: int | None = None           # None: budget_per_param per parameter (and raised where seeds disagree)
    duration_s: float | None = None     # None: the scenarios' own durations
    budget_per_param: int = tune.BUDGET_PER_PARAM
    check_per_param: int = CHECK_PER_PARAM


def compose(base: Path, condition: Path, out: Path, duration_s: float | None = None) -> Path:
    """A base scenario with a condition file appended (and optionally a shorter run)."""
    text = base.read_text(encoding="utf-8").rstrip("\n")
    text += f"\n\n; ---- study condition {condition.stem} ({condition.name})\n"
    text += condition.read_text(encoding="utf-8")
    if duration_s is not None:
        # in the base's [scenario] section: a section and a key may be given once
        text = ini_text.set_keys(text, {"scenario": {"duration_s": f"{duration_s:g}"}})
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out


def condition_file(root: Path, cond: str, study_dir: Path | None = None) -> Path:
    """scenarios/study/<cond>.ini (or in ``study_dir``)."""
    return Path(study_dir or root / STUDY_DIR) / f"{cond}.ini"


def condition_files(root: Path, out: Path, cond: str, cfg: Config, study_dir: Path | None = None
                    ) -> tuple[list[Path], dict[str, Path]]:
    cfile = condition_file(root, cond, study_dir)
    if not cfile.is_file():
        raise FileNotFoundError(f"{cfile}: no such study condition")
    d = out / "scenarios" / cond
    tunes = [compose(root / s, cfile, d / Path(s).name, cfg.duration_s) for s in tune.TUNE_SCENARIOS]
    evals = {t: compose(root / s, cfile, d / Path(s).name, cfg.duration_s) for t, s in EVAL.items()}
    return tunes, evals


def gate_files(root: Path, out: Path, cond: str, duration_s: float | None = None, study_dir: Path | None = None
               ) -> list[Path]:
    """The gate's scenarios (tune.GATE_SCENARIOS) with the condition appended."""
    cfile = condition_file(root, cond, study_dir)
    d = out / "scenarios" / cond
    return [compose(root / s, cfile, d / Path(s).name, duration_s) for s in tune.GATE_SCENARIOS]


def gate_for(binary: Path, root: Path, controller: str, cond: str, scenarios: Sequence[Path], plant_file: Path,
             derived_dir: Path) -> tune.Gate:
    """The acceptance gate of a condition: its gate scenarios on its plant and that plant's
    extremes (the drift's end state held, the corners of a drift or mismatch; for nominal the
    corners of the uncertainty box, as in `make tune`)."""
    return tune.Gate(binary, controller, root, scenarios, plant_file=plant_file, derived_dir=derived_dir,
                     extremes=None if cond == "nominal" else ())


def tuning_plants(cond: str, plant_file: Path) -> tuple[tune.TunePlant, ...]:
    """nominal: the plants of `make tune` (nominal and the slow corner); every other
    condition: its own plant (the condition file says it)."""
    if cond == "nominal":
        return tune.tune_plants(linear.read_plant_physics(plant_file))
    return (tune.TunePlant(cond, {}, f"the plant of condition {cond} (scenarios/study/{cond}.ini)"),)


# ------------------------------------------------------------------ distribution
class Cluster:
    """Dask distributed: a LocalCluster of single-threaded worker processes, or an
    existing scheduler.  map(fn, args) runs fn(*a) for every a on the workers."""

    def __init__(self, scheduler: str | None, workers: int):
        from dask.distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, host="127.0.0.1")
            self.client = Client(self.cluster)
        self.where = scheduler or f"LocalCluster({workers} workers)"
        self.n_workers = len(self.client.scheduler_info().get("workers", {})) or workers

    def map(self, fn: Callable, args: Sequence[tuple]) -> list:
        if not args:
            return []
        futs = self.client.map(fn, *zip(*args), pure=False)
        return self.client.gather(futs)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def run_one(binary: str, root: str, scenario: str, controller: str, params: str, fixed: bool,
            sets: Mapping[str, float], csv_path: str | None = None) -> dict:
    """One runner run (a module-level function for Dask)."""
    try:
        return silrun.run(binary, scenario, controller, fixed=fixed, params=params, sets=sets, root=root,
                          csv=csv_path)
    except silrun.SilError as exc:
        return {"failed": exc.reason}


# ------------------------------------------------------------------------ study
def _log(msg: str) -> None:
    print(msg, flush=True)  # progress shows at once through pipes and make




def seed_spread(js: Sequence[float]) -> float:
    """(max - min) / min of the seeds' final J."""
    js = [j for j in js if math.isfinite(j)]
    return (max(js) - min(js)) / min(js) if js and min(js) > 0 else math.inf


def study_controllers() -> tuple[str, ...]:
    """The controllers a study tunes: every controller of the runner (silrun.CONTROLLERS) that
    has a search space in the schema (tune.SPACES), each after the controllers it contains
    (tune.NESTS), else in the runner's order."""
    have = [c for c in silrun.CONTROLLERS if c in tune.SPACES]
    out: list[str] = []

    def add(c: str, path: tuple[str, ...] = ()) -> None:
        if c in out or c not in have:
            return
        if c in path:
            raise ValueError(f"tune.NESTS: {' > '.join(path + (c,))} is a cycle")
        for small in tune.NESTS.get(c, ()):
            add(small, path + (c,))
        out.append(c)

    for c in have:
        add(c)
    return tuple(out)


def label(c: str) -> str:
    return LABEL.get(c, c.upper())


def nest_tol(big: str, small: str) -> float:
    return NEST_TOL.get((big, small), NEST_TOL_EXACT)


# ------------------------------------------------------------------- the cell cache
#: bump when the meaning of a cached cell changes in a way the hashed code does not show
CACHE_VERSION = 1
#: the study's own functions that decide what a cell computes (their source is hashed)
_CELL_CODE = ("compose", "condition_files", "gate_files", "gate_for", "tuning_plants", "tune_cell")


def study_code_hash(root: Path, binary: Path) -> str:
    """The hash of the code a cell depends on: provenance.code_files and the study's own
    functions that set a cell up."""
    import inspect

    src = {n: inspect.getsource(globals()[n]) for n in _CELL_CODE}
    return provenance.inputs_hash(provenance.code_files(root, binary), {"version": CACHE_VERSION, "study": src})


def cell_key(code: str, cond: str, c: str, seed: int, per_param: int, budget: int | None, tunes: Sequence[Path],
             gates: Sequence[Path], plant_file: Path, init_file: Path, nested: Mapping[str, Mapping[str, float]]
             ) -> str:
    """The key of one tuning cell (condition x controller x seed): the code, the scenario files
    the cell runs (tuning and gate scenarios with the condition appended: their contents), the
    plant file, the incumbent file, the budget, the seed and the nested points it starts from."""
    files = {f"tune:{Path(p).name}": p for p in tunes}
    files.update({f"gate:{Path(p).name}": p for p in gates})
    files.update({"plant": plant_file, "init": init_file})
    return provenance.inputs_hash(files, {"kind": "tune", "code": code, "condition": cond, "controller": c,
                                          "seed": seed, "per_param": per_param, "budget": budget,
                                          "nested": {k: dict(v) for k, v in nested.items()}})


def tune_cell(binary: Path, root: Path, out: Path, cond: str, c: str, seed: int, tunes: Sequence[Path],
              gates: Sequence[Path], plant_file: Path, nested: Mapping[str, Mapping[str, float]], per_param: int,
              budget: int | None, map_fn: Callable) -> dict:
    """One tuning cell: the tuner on the condition's tuning scenarios, gated; returns the
    tuner's record and the text of the file it wrote (or "failed")."""
    init = root / "params" / f"ctl_{c}.ini"
    label_ = f"{cond}/{c}/seed{seed}"
    derived = out / "scenarios" / cond / "derived"
    gate = gate_for(binary, root, c, cond, gates, plant_file, derived)
    try:
        res = tune.tune_controller(
            c, binary=binary, root=root, init_file=init, plant_file=plant_file, budget=budget, seed=seed,
            candidates=nested, scenarios=[str(p) for p in tunes], plants=tuning_plants(cond, plant_file),
            map_fn=map_fn, derived_dir=derived, label=label_, log=lambda m: None,
            budget_per_param=per_param, gate=gate)
    except tune.TuneError as exc:
        return {"failed": str(exc), "J_tuned_m": math.inf, "evaluations": 0, "wall_s": 0.0}
    tmp = out / "params" / cond / f"seed{seed}" / f".ctl_{c}.ini.new"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    tune.write_params(c, res, init, tmp, when)
    res["params_text"] = tmp.read_text(encoding="utf-8")
    res["params_flat"] = tune.read_ini_flat(tmp)
    tmp.unlink()
    return res


def _rate(done: int, elapsed: float, left: int) -> str:
    if done <= 0 or left <= 0:
        return ""
    eta = elapsed / done * left
    return f", ETA {eta / 60:.0f} min at the rate so far" if eta >= 120 else f", ETA {eta:.0f} s at the rate so far"


def run_study(binary: Path, root: Path, out: Path, cfg: Config, cluster: Cluster, plant_file: Path,
              log: Callable[[str], None] = _log, cache_dir: Path | None = None, study_dir: Path | None = None) -> dict:
    """The study; with ``cache_dir`` every cell (condition x controller x seed, and each
    file's convergence check) is looked up by its key first and stored as soon as it ends."""
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    cache = provenance.CellCache(cache_dir)
    code = study_code_hash(root, binary)
    run_id = provenance.new_run_id()
    lock = threading.Lock()
    files = {c: condition_files(root, out, c, cfg, study_dir) for c in cfg.conditions}
    gates = {c: gate_files(root, out, c, cfg.duration_s, study_dir) for c in cfg.conditions}
    order = [x for x in study_controllers() if x in cfg.controllers]
    n_cells = len(cfg.conditions) * len(cfg.seeds) * len(order)
    tuning: dict[tuple[str, str, int], dict] = {}
    cells: dict[tuple[str, str], dict] = {}
    count = {"cached": 0, "computed": 0, "done": 0, "keys": {}}

    def nested_of(c: str, best: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
        return {f"nested_{s}": tune.nested_point(s, c, best[s]) for s in tune.NESTS.get(c, ()) if s in best}

    def key_of(cond: str, c: str, seed: int, best: Mapping[str, Mapping[str, float]], per_param: int) -> str:
        return cell_key(code, cond, c, seed, per_param, cfg.budget, files[cond][0], gates[cond], plant_file,
                        root / "params" / f"ctl_{c}.ini", nested_of(c, best))

    def plan() -> int:
        """How many cells of the base budget are in the cache already (following the nesting
        through cached cells only; a budget raise is counted when it happens)."""
        found = 0
        for cond in cfg.conditions:
            best: dict[int, dict | None] = {s: {} for s in cfg.seeds}
            for c in order:
                for s in cfg.seeds:
                    if best[s] is None or any(x not in best[s] for x in tune.NESTS.get(c, ()) if x in order):
                        best[s] = None
                        continue
                    hit = cache.get(key_of(cond, c, s, best[s], cfg.budget_per_param))
                    if hit is None:
                        best[s] = None
                        continue
                    found += 1
                    if "params_flat" in hit:
                        best[s][c] = hit["params_flat"]
        return found

    def resolve(cond: str, c: str, seed: int, best: Mapping[str, Mapping[str, float]], per_param: int) -> dict:
        key = key_of(cond, c, seed, best, per_param)
        hit = cache.get(key)
        if hit is not None:
            hit["cached"] = True
        else:
            hit = tune_cell(binary, root, out, cond, c, seed, files[cond][0], gates[cond], plant_file,
                            nested_of(c, best), per_param, cfg.budget, cluster.map)
            hit["cached"] = False
            # a cell the tuner could not give a file is a result too (TuneError: deterministic)
            cache.put(key, {**hit, "cell": f"{cond}/{c}/seed{seed}", "run_id": run_id})
        hit["cell_key"] = key
        if "params_text" in hit:
            pf = out / "params" / cond / f"seed{seed}" / f"ctl_{c}.ini"
            provenance.write_atomic(pf, hit["params_text"] + f"; study: run {run_id}, cell inputs sha256 {key}\n")
            hit["params_file"] = str(pf)
        with lock:
            count["cached" if hit["cached"] else "computed"] += 1
            count["keys"][(cond, c, seed)] = key
        return hit

    cached0 = plan()
    log(f"study {run_id}: {n_cells} cells (conditions x controllers x seeds): {cached0} in the cache "
        f"({cache_dir or 'no cache'}), {n_cells - cached0} to run; a budget raise adds cells")

    def condition(cond: str) -> None:
        best_full: dict[int, dict[str, dict[str, float]]] = {s: {} for s in cfg.seeds}
        for c in order:
            per_param = cfg.budget_per_param
            raises = 0
            while True:
                with ThreadPoolExecutor(max_workers=len(cfg.seeds)) as pool:
                    futs = {s: pool.submit(resolve, cond, c, s, best_full[s], per_param) for s in cfg.seeds}
                    res = {s: f.result() for s, f in futs.items()}
                spread_j = seed_spread([r["J_tuned_m"] for r in res.values()])
                if spread_j <= AGREE_REL or raises >= RAISES or cfg.budget is not None:
                    break
                raises += 1
                per_param *= RAISE_FACTOR
                log(f"{cond}/{c}: the seeds' final J differ by {100 * spread_j:.2g} %: budget raised to "
                    f"{per_param} per parameter")
            for s, r in res.items():
                if "params_flat" in r:
                    best_full[s][c] = r["params_flat"]
            with lock:
                for s, r in res.items():
                    tuning[(cond, c, s)] = r
                count["done"] += len(res)
                cells[(cond, c)] = {"seed_spread": spread_j, "raises": raises, "per_param": per_param,
                                    "converged": spread_j <= AGREE_REL,
                                    "gate_rejected": sum(len(r.get("gate_rejected", [])) for r in res.values()),
                                    "failed_seeds": [s for s, r in res.items() if "failed" in r]}
                el = time.perf_counter() - t_start
                for k, (s, r) in enumerate(res.items()):
                    how = "cached" if r.get("cached") else "tuned"
                    log(f"[{count['done'] - len(res) + k + 1:3d}/{n_cells}] {how} {cond}/{c}/seed{s}: J "
                        f"{r['J_tuned_m'] * 1e3:.4f} mm (from {r.get('best_origin', 'no file')}), {r['evaluations']} "
                        f"evaluations ({r.get('stop', r.get('failed'))}), gate turned away "
                        f"{len(r.get('gate_rejected', []))}; {el:.0f} s elapsed")
                log(f"  {cond}/{c}: seeds within {100 * spread_j:.2g} %"
                    + ("" if spread_j <= AGREE_REL else " (not converged)")
                    + f"; cells: {count['cached']} cached, {count['computed']} computed, "
                      f"{n_cells - count['done']} to go" + _rate(count["computed"], el, n_cells - count["done"]))

    # the conditions in parallel; each tunes the seeds of one controller at a time (the nesting
    # needs the smaller controllers first, the agreement test all seeds of a cell)
    with ThreadPoolExecutor(max_workers=max(1, len(cfg.conditions))) as pool:
        for f in [pool.submit(condition, c) for c in cfg.conditions]:
            f.result()

    # the study's own convergence check: a different optimiser (Powell) polishes each final file
    checks: dict[tuple[str, str, int], dict] = {}
    if cfg.check_per_param > 0:
        def check(key):
            cond, c, seed = key
            r = tuning[key]
            ck = provenance.inputs_hash({}, {"kind": "check", "cell": r["cell_key"], "per_param": cfg.check_per_param,
                                             "file": r["params_text"]})
            hit = cache.get(ck)
            if hit is not None:
                with lock:
                    count["checks_cached"] += 1
                return key, hit["check"]
            tunes, _ = files[cond]
            obj = tune.Objective(binary, c, Path(r["params_file"]), root, scenarios=[str(p) for p in tunes],
                                 plant_file=plant_file, plants=tuning_plants(cond, plant_file),
                                 derived_dir=out / "scenarios" / cond / "derived")
            n = cfg.check_per_param * len(tune.spaces_for(plant_file)[c])
            v = tune.convergence_check(c, obj, tune.read_ini_flat(r["params_file"]), n, cluster.map, plant_file)
            cache.put(ck, {"check": v, "cell": f"{cond}/{c}/seed{seed}", "run_id": run_id})
            return key, v
        count["checks_cached"] = 0
        keys = [k for k, r in tuning.items() if "params_file" in r]
        with ThreadPoolExecutor(max_workers=max(1, min(len(keys), 4 * cluster.n_workers))) as pool:
            for key, v in pool.map(check, keys):
                checks[key] = v
        log(f"convergence check: {len(checks)} files polished by Powell ({count['checks_cached']} from the cache), "
            f"largest gain {100 * max((v['gain_rel'] for v in checks.values()), default=0.0):.3g} %")
    tuning = {k: v for k, v in tuning.items() if "params_file" in v}
    log(f"study {run_id}: cells {count['cached']} from the cache, {count['computed']} computed")

    # evaluation: sine and trapezoid, both builds
    jobs, keys = [], []
    for (cond, c, seed), res in sorted(tuning.items()):
        for traj, scen in files[cond][1].items():
            for build in silrun.BUILDS:
                jobs.append((str(binary), str(root), str(scen), c, res["params_file"], build == "fixed", {}))
                keys.append((cond, traj, c, build, seed))
    log(f"evaluating {len(jobs)} runs")
    evals = dict(zip(keys, cluster.map(run_one, jobs)))

    # ablation of ASSG (best seed per condition, float build)
    abl_rows: list[dict] = []
    if "assg" in cfg.controllers:
        ajobs, akeys = [], []
        for cond in cfg.conditions:
            have = [s for s in cfg.seeds if (cond, "assg", s) in tuning]
            if not have:
                continue  # no ASSG file of this condition passed the gate
            seed = min(have, key=lambda s: tuning[(cond, "assg", s)]["J_tuned_m"])
            pf = tuning[(cond, "assg", seed)]["params_file"]
            p = tune.read_ini_flat(pf)
            for traj, scen in files[cond][1].items():
                csvp = out / "csv" / f"{cond}_{traj}_assg_seed{seed}.csv"
                csvp.parent.mkdir(parents=True, exist_ok=True)
                r = run_one(str(binary), str(root), str(scen), "assg", pf, False, {}, str(csvp))
                ops = operating_gains(csvp)
                for v in ABLATIONS:
                    ajobs.append((str(binary), str(root), str(scen), "assg", pf, False, ablation_sets(v, p, ops)))
                    akeys.append((cond, traj, v, seed))
        for k, r in zip(akeys, cluster.map(run_one, ajobs)):
            abl_rows.append({"condition": k[0], "trajectory": k[1], "variant": k[2], "seed": k[3],
                             "rmse_m": r.get("rmse_m", math.nan)})
    wall = time.perf_counter() - t_start
    eval_files = {f"eval:{cond}:{t}": p for cond in cfg.conditions for t, p in files[cond][1].items()}
    digest = provenance.inputs_hash(eval_files, {
        "code": code, "config": dataclasses.asdict(cfg),
        "cells": {"/".join(map(str, k)): v for k, v in sorted(count["keys"].items())}})
    summary = write_outputs(out, cfg, tuning, evals, abl_rows, wall, cluster.where, cells, checks,
                            run=(run_id, digest), cache_counts=(count["cached"], count["computed"]))
    log(f"study: done in {wall:.0f} s on {cluster.where}; wrote {out / 'study.md'}")
    return summary


def operating_gains(csv_path: Path) -> dict[str, float]:
    """The time-mean of ASSG's adapted gains in a run (its CSV): the operating point
    that frozen_gains keeps."""
    import numpy as np

    a = np.genfromtxt(csv_path, delimiter=",", names=True)
    return {"pid.kp": float(np.mean(a["kp"])), "pid.ki": float(np.mean(a["ki"])), "pid.kd": float(np.mean(a["kd"]))}


def ablation_sets(variant: str, p: Mapping[str, float], ops: Mapping[str, float]) -> dict[str, float]:
    if variant == "tuned":
        return {}
    if variant == "no_compensation":
        return {"sgp.k_sg": 0.0}
    if variant == "frozen_gains":
        g = {k: tune.round_sig(v) for k, v in ops.items()}
        out = {"adapt.eta_p": 0.0, "adapt.eta_i": 0.0, "adapt.eta_d": 0.0, **g}
        for n, k in (("kp", "pid.kp"), ("ki", "pid.ki"), ("kd", "pid.kd")):
            out[f"adapt.{n}_min"] = min(p[f"adapt.{n}_min"], g[k])
            out[f"adapt.{n}_max"] = max(p[f"adapt.{n}_max"], g[k])
        return out
    if variant == "no_prediction":
        return {"sgp.pred_weight": 0.0, "sgp.preview": 0.0}
    raise ValueError(variant)


# ---------------------------------------------------------------------- outputs
STUDY_COLS = ("condition", "trajectory", "controller", "build", "seed", "rmse_m", "are_pct", "max_abs_err_m",
              "energy_j", "u_hf_rms_rpm")
TUNING_COLS = ("condition", "controller", "seed", "J", "evaluations", "seconds")
ABL_COLS = ("condition", "trajectory", "variant", "rmse_m")
BOUND_KEYS = tuple(f"{g}_at_{b}_s" for g in ("kp", "ki", "kd") for b in ("min", "max"))


def _w(path: Path, cols: Sequence[str], rows: Sequence[Mapping]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([r[c] for c in cols])


#: the study's record of its outputs (provenance): run id, inputs hash, each file's sha256
MANIFEST = "study_manifest.json"


def write_outputs(out: Path, cfg: Config, tuning: dict, evals: dict, abl_rows: list, wall: float, where: str,
                  cells: Mapping | None = None, checks: Mapping | None = None,
                  run: tuple[str, str] = ("unnamed", ""), cache_counts: tuple[int, int] | None = None) -> dict:
    """The study's files; each records the run (``run``: its id and the hash of its inputs):
    study.md in its first paragraph, the tuned files in a last comment line, and the manifest
    (MANIFEST) with the sha256 of every file written, so that a file of another run is told apart."""
    run_id, digest = run
    rows = []
    for (cond, traj, c, build, seed), r in sorted(evals.items()):
        rows.append({"condition": cond, "trajectory": traj, "controller": c, "build": build, "seed": seed,
                     **{k: r.get(k, math.nan) for k in STUDY_COLS[5:]}})
    _w(out / "study.csv", STUDY_COLS, rows)
    trows = [{"condition": k[0], "controller": k[1], "seed": k[2], "J": v["J_tuned_m"],
              "evaluations": v["evaluations"], "seconds": round(v["wall_s"], 1)} for k, v in sorted(tuning.items())]
    _w(out / "study_tuning.csv", TUNING_COLS, trows)
    _w(out / "ablation.csv", ABL_COLS, abl_rows)
    brows = [{"condition": k[0], "trajectory": k[1], "build": k[3], "seed": k[4], **{b: r.get(b) for b in BOUND_KEYS}}
             for k, r in sorted(evals.items()) if k[2] == "assg"]
    _w(out / "study_bounds.csv", ("condition", "trajectory", "build", "seed", *BOUND_KEYS), brows)
    (out / "study_tuning.json").write_text(json.dumps({f"{k[0]}/{k[1]}/seed{k[2]}": {
        **{x: v.get(x) for x in ("J_tuned_m", "evaluations", "stop", "best_origin", "candidates_j_m", "budget",
                                 "written", "restarts", "polish_gain_rel", "aborted_evaluations",
                                 "checked_evaluations", "sil_runs", "sil_steps", "gate_rejected", "picked")},
        "convergence_check": (checks or {}).get(k)}
        for k, v in sorted(tuning.items())}, indent=1, default=float) + "\n", encoding="utf-8")
    md = report(cfg, rows, trows, abl_rows, brows, tuning, wall, where, cells or {}, checks or {},
                run=run, cache_counts=cache_counts)
    (out / "study.md").write_text(md, encoding="utf-8")
    written = ["study.csv", "study_tuning.csv", "ablation.csv", "study_bounds.csv", "study_tuning.json", "study.md"]
    try:
        plot(out / "study_rmse.png", cfg, rows)
        written.append("study_rmse.png")
    except ImportError:
        pass
    written += [str(Path(v["params_file"]).relative_to(out)) for _, v in sorted(tuning.items())]
    manifest = {"generator": "make study (python -m assg_tools.study)", "run_id": run_id, "inputs_sha256": digest,
                "cells": {f"{k[0]}/{k[1]}/seed{k[2]}": v.get("cell_key") for k, v in sorted(tuning.items())},
                "files": {f: provenance.file_sha256(out / f) for f in written}}
    provenance.write_atomic(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    return {"rows": rows, "tuning": trows}


def spread(xs: Sequence[float]) -> tuple[float, float, float]:
    xs = [x for x in xs if isinstance(x, float) and math.isfinite(x)]
    if not xs:
        return (math.nan,) * 3
    return statistics.fmean(xs), min(xs), max(xs)


def report(cfg, rows, trows, abl_rows, brows, tuning, wall, where, cells=None, checks=None, run=("unnamed", ""),
           cache_counts=None) -> str:
    cells, checks = cells or {}, checks or {}
    cached = "" if cache_counts is None else (f" Of its {sum(cache_counts)} tuning cells {cache_counts[0]} came from "
                                              f"the cell cache (tuned by an earlier run with the same inputs) and "
                                              f"{cache_counts[1]} were tuned by this run.")
    L = ["# The controller study", "",
         f"Conditions {', '.join(cfg.conditions)}; controllers {', '.join(label(c) for c in cfg.controllers)}; "
         f"seeds {', '.join(map(str, cfg.seeds))}; every controller tuned by the same procedure (tools/assg_tools/"
         "tune.py: IPOP-CMA-ES with restarts and a Nelder–Mead polish from the best of the incumbent file, the "
         "hand-set start and the nested points of the simpler controllers, the best finalist that passes the "
         "acceptance gate written) on the condition's tuning scenarios, evaluated on its sine and trapezoid in both "
         f"builds. Plant file {plant_desc()}. Ran on {where} in {wall:.0f} s.{cached} "
         "Generated by `make study`; nothing in it is typed by hand.", "",
         f"Provenance: {provenance.stamp(*run)} (every file of this run: `{MANIFEST}`).", ""]
    L += ["## RMSE [mm], float build: mean over the seeds (min–max)", ""]
    for traj in EVAL:
        L += [f"### {traj}", "", "| condition | " + " | ".join(label(c) for c in cfg.controllers) + " | ranking |",
              "|---|" + "---|" * (len(cfg.controllers) + 1)]
        for cond in cfg.conditions:
            st = {c: spread([r["rmse_m"] for r in rows if r["condition"] == cond and r["trajectory"] == traj
                             and r["controller"] == c and r["build"] == "float"]) for c in cfg.controllers}
            cols = [f"{st[c][0] * 1e3:.3f} ({st[c][1] * 1e3:.3f}–{st[c][2] * 1e3:.3f})" for c in cfg.controllers]
            L.append(f"| {cond} | " + " | ".join(cols) + f" | {paired_ranking(rows, cond, traj, cfg)} |")
        L.append("")
    L += ["A ranking puts `<` between two neighbours where the 95 % paired bootstrap interval of their RMSE ratio "
          f"(seed k against seed k, {BOOT_N} resamples of the seeds) excludes 1, and `≈` (a tie) where it does not.",
          ""]
    L += flash_section(cfg, rows, lambda cond, c: cell_converged(cond, c, cfg, tuning, cells, checks))
    L += convergence_section(cfg, tuning, cells, checks)
    L += ["## Tuning", "", "| condition | controller | seed | J [mm] | from | evaluations | stop | seconds |",
          "|---|---|---|---|---|---|---|---|"]
    for (cond, c, seed), v in sorted(tuning.items()):
        L.append(f"| {cond} | {label(c)} | {seed} | {v['J_tuned_m'] * 1e3:.4f} | {v['best_origin']} | "
                 f"{v['evaluations']} | {v['stop']} | {v['wall_s']:.0f} |")
    L += ["", "### Nesting: J of a controller against the controllers it contains (same condition and seed)", ""]
    for big, small in [(b, x) for b in cfg.controllers for x in tune.NESTS.get(b, ())]:
        tol = nest_tol(big, small)
        for cond in cfg.conditions:
            for seed in cfg.seeds:
                if (cond, big, seed) in tuning and (cond, small, seed) in tuning:
                    jb, js = tuning[(cond, big, seed)]["J_tuned_m"], tuning[(cond, small, seed)]["J_tuned_m"]
                    ok = "holds" if jb <= js * (1 + tol) else "VIOLATED"
                    L.append(f"- {cond}, seed {seed}: J({label(big)}) = {jb * 1e3:.4f} mm, J({label(small)}) = "
                             f"{js * 1e3:.4f} mm: {ok} (tolerance {tol:g}, the nesting error)")
    if abl_rows:
        L += ["", "## ASSG ablation (best seed, float build), RMSE [mm]", "",
              "| condition | trajectory | " + " | ".join(ABLATIONS) + " |", "|---|---|" + "---|" * len(ABLATIONS)]
        for cond in cfg.conditions:
            for traj in EVAL:
                v = {r["variant"]: r["rmse_m"] for r in abl_rows if r["condition"] == cond and r["trajectory"] == traj}
                L.append(f"| {cond} | {traj} | " + " | ".join(f"{v.get(a, math.nan) * 1e3:.3f}" for a in ABLATIONS)
                         + " |")
    if brows:
        L += ["", "## eq. 21 in practice: seconds each ASSG gain sits at a bound (float build, mean over seeds)", "",
              "| condition | trajectory | " + " | ".join(BOUND_KEYS) + " |", "|---|---|" + "---|" * len(BOUND_KEYS)]
        for cond in cfg.conditions:
            for traj in EVAL:
                sel = [b for b in brows if b["condition"] == cond and b["trajectory"] == traj and b["build"] == "float"]
                L.append(f"| {cond} | {traj} | " + " | ".join(
                    f"{spread([float(b[k]) for b in sel if b[k] is not None])[0]:.2f}" for k in BOUND_KEYS) + " |")
    if "paper_like" in cfg.conditions and "pid" in cfg.controllers:
        m = spread([r["rmse_m"] for r in rows if r["condition"] == "paper_like" and r["trajectory"] == "sine"
                    and r["controller"] == "pid" and r["build"] == "float"])[0]
        L += ["", "## paper_like: the hypothesis test", "",
              f"Hypothesis: under scenarios/study/paper_like.ini a fairly tuned PID lands near the paper's 6.3 mm "
              f"(Table 4, sine). Measured: {m * 1e3:.3f} mm. "
              + ("Within a factor 2 of 6.3 mm: the hypothesis is not rejected." if 3.15e-3 <= m <= 12.6e-3 else
                 "Not within a factor 2 of 6.3 mm: the hypothesis is rejected; this condition does not explain "
                 "the paper's numbers.")]
    return "\n".join(L) + "\n"


BOOT_N = 10000
BOOT_SEED = 19


def seed_rmse(rows, cond: str, traj: str, c: str) -> dict[int, float]:
    return {int(r["seed"]): float(r["rmse_m"]) for r in rows if r["condition"] == cond and r["trajectory"] == traj
            and r["controller"] == c and r["build"] == "float" and math.isfinite(float(r["rmse_m"]))}


def paired_ratio(a: Mapping[int, float], b: Mapping[int, float]) -> tuple[float, float, float]:
    """The mean over the shared seeds of RMSE(a) / RMSE(b) and its 95 % bootstrap interval
    (the seeds resampled with replacement, BOOT_N times, seeded)."""
    import numpy as np

    seeds = sorted(set(a) & set(b))
    if not seeds:
        return (math.nan,) * 3
    x = np.array([a[s] / b[s] for s in seeds])
    rng = np.random.default_rng(BOOT_SEED)
    means = x[rng.integers(0, len(x), size=(BOOT_N, len(x)))].mean(axis=1)
    return float(x.mean()), float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def paired_ranking(rows, cond: str, traj: str, cfg) -> str:
    data = {c: seed_rmse(rows, cond, traj, c) for c in cfg.controllers}
    data = {c: v for c, v in data.items() if v}
    if not data:
        return "no files"
    order = sorted(data, key=lambda c: statistics.fmean(data[c].values()))
    out = label(order[0])
    for a, b in zip(order, order[1:]):
        _, lo, hi = paired_ratio(data[a], data[b])
        out += (" < " if hi < 1.0 else " ≈ ") + label(b)
    return out


def cell_converged(cond: str, c: str, cfg, tuning, cells, checks) -> bool:
    """The convergence table's verdict of a cell: files from every seed that did not fail, the
    seeds' J within AGREE_REL, and the Powell check's gain within CHECK_GOAL_REL."""
    ks = [(cond, c, s) for s in cfg.seeds if (cond, c, s) in tuning]
    if not ks:
        return False
    cell = cells.get((cond, c), {})
    gains = [checks[k]["gain_rel"] for k in ks if k in checks]
    spread_j = cell.get("seed_spread", seed_spread([tuning[k]["J_tuned_m"] for k in ks]))
    return spread_j <= AGREE_REL and (not gains or max(gains) <= CHECK_GOAL_REL) and not cell.get("failed_seeds")


def flash_section(cfg, rows, converged: Callable[[str, str], bool] | None = None) -> list[str]:
    """Per condition: the controller to flash (lowest mean RMSE ratio over both trajectories'
    seeds) and its margin: the paired ratio to the runner-up with its interval, per trajectory.
    ``converged(cond, c)``: the convergence table's verdict; a choice that rests on a cell that
    did not converge (the winner's or the runner-up's) says so: it is provisional."""
    L = ["## The controller to flash, per condition", "",
         "The controller with the lowest mean RMSE over the sine and the trapezoid (float build, mean over the "
         "seeds), and its margin: its RMSE over the runner-up's, paired by seed, with the 95 % bootstrap interval. "
         "A margin whose interval includes 1 is a tie: flash either. Where the winner's or the runner-up's tuning "
         "did not converge (the convergence table below), the choice is **provisional**: a converged tuning may "
         "change it.", ""]

    def provisional(cond: str, a: str, b: str | None) -> str:
        if converged is None:
            return ""
        bad = [x for x in (a, b) if x is not None and not converged(cond, x)]
        return ("; **provisional**: the tuning of " + " and ".join(label(x) for x in bad) + " did not converge"
                if bad else "")

    for cond in cfg.conditions:
        score = {}
        for c in cfg.controllers:
            v = [statistics.fmean(d.values()) for d in (seed_rmse(rows, cond, t, c) for t in EVAL) if d]
            if len(v) == len(EVAL):
                score[c] = statistics.fmean(v)
        if len(score) < 1:
            L.append(f"- **{cond}**: no controller has files for both trajectories.")
            continue
        order = sorted(score, key=score.get)
        if len(order) == 1:
            L.append(f"- **{cond}**: flash {label(order[0])} (the only one with files)"
                     + provisional(cond, order[0], None) + ".")
            continue
        a, b = order[0], order[1]
        parts, tie = [], False
        for t in EVAL:
            m, lo, hi = paired_ratio(seed_rmse(rows, cond, t, a), seed_rmse(rows, cond, t, b))
            tie = tie or not hi < 1.0
            parts.append(f"{t} {m:.3f} [{lo:.3f}, {hi:.3f}]")
        verdict = "a tie with " + label(b) if tie else "ahead of " + label(b)
        L.append(f"- **{cond}**: flash **{label(a)}** ({verdict}); RMSE({label(a)}) / RMSE({label(b)}): "
                 + ", ".join(parts) + provisional(cond, a, b) + ".")
    L.append("")
    return L


def convergence_section(cfg, tuning, cells, checks) -> list[str]:
    L = ["## Convergence of the tuning", "",
         f"Per cell: the spread of the seeds' final J ((max − min) / min; goal ≤ {100 * AGREE_REL:g} %, else the "
         f"budget is raised {RAISE_FACTOR}× up to {RAISES} time(s) and the cell is marked **not converged**), the "
         "largest gain of the study's own convergence check (a bounded Powell polish of each final file on the same "
         f"objective, {CHECK_PER_PARAM} evaluations per parameter; goal ≤ {100 * CHECK_GOAL_REL:g} %), the "
         "candidates the acceptance gate turned away (finalists with a lower J than the file written, summed over "
         "the seeds), and the cost.", "",
         "| condition | controller | seeds' J [mm] | spread | budget / parameter | Powell gain (max) | turned away by "
         "the gate | evaluations (aborted, checked) | runner runs | control steps | verdict |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for cond in cfg.conditions:
        for c in cfg.controllers:
            ks = [(cond, c, s) for s in cfg.seeds if (cond, c, s) in tuning]
            cell = cells.get((cond, c), {})
            if not ks:
                L.append(f"| {cond} | {label(c)} | no file passed the gate | | | | {cell.get('gate_rejected', '')} "
                         "| | | | **not converged** |")
                continue
            js = [tuning[k]["J_tuned_m"] for k in ks]
            gains = [checks[k]["gain_rel"] for k in ks if k in checks]
            gain = max(gains) if gains else math.nan
            spread_j = cell.get("seed_spread", seed_spread(js))
            ok = cell_converged(cond, c, cfg, tuning, cells, checks)
            ev = sum(tuning[k]["evaluations"] for k in ks)
            ab = sum(tuning[k].get("aborted_evaluations", 0) for k in ks)
            ch = sum(tuning[k].get("checked_evaluations", 0) for k in ks)
            L.append(f"| {cond} | {label(c)} | " + " / ".join(f"{j * 1e3:.4f}" for j in js)
                     + f" | {100 * spread_j:.2f} % | {cell.get('per_param', '')} | "
                     + (f"{100 * gain:.2f} %" if gains else "not run") + f" | {cell.get('gate_rejected', 0)} | "
                     f"{ev} ({ab}, {ch}) | {sum(tuning[k].get('sil_runs', 0) for k in ks)} | "
                     f"{sum(tuning[k].get('sil_steps', 0) for k in ks) / 1e6:.1f} M | "
                     + ("converged" if ok else "**not converged**") + " |")
    L.append("")
    return L


def plant_desc(plant_file: Path | None = None) -> str:
    """The plant file and its valve set, for the report."""
    pf = plant_file or silrun.repo_root() / tune.DEFAULT_PLANT
    vs = ini_text.read_ini(pf).get("valves", {}).get("valve_set", "?")
    return f"{Path(pf).name}, valve set `{vs}` (docs/plant.md)"


def plot(path: Path, cfg: Config, rows) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(EVAL), figsize=(6 * len(EVAL), 4), squeeze=False)
    w = 0.8 / len(cfg.controllers)
    for ax, traj in zip(axes[0], EVAL):
        for i, c in enumerate(cfg.controllers):
            st = [spread([r["rmse_m"] * 1e3 for r in rows if r["condition"] == cond and r["trajectory"] == traj
                          and r["controller"] == c and r["build"] == "float"]) for cond in cfg.conditions]
            x = np.arange(len(cfg.conditions)) + i * w
            m = np.array([s[0] for s in st])
            # the mean of equal values can differ from them in the last bit: clip the whiskers at 0
            lo = np.maximum(m - np.array([s[1] for s in st]), 0.0)
            hi = np.maximum(np.array([s[2] for s in st]) - m, 0.0)
            ax.bar(x, m, w, label=label(c), yerr=[lo, hi], capsize=2)
        ax.set_xticks(np.arange(len(cfg.conditions)) + 0.4 - w / 2, cfg.conditions, rotation=20)
        ax.set_yscale("log")
        ax.set_ylabel("RMSE [mm] (bars: seed mean, whiskers: min-max)")
        ax.set_title(traj)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def measure_cost(binary: Path, root: Path, out: Path, conditions: Sequence[str], repeats: int = 4,
                 log: Callable[[str], None] = print) -> dict:
    """CPU seconds per evaluation of J (runner processes, and this process's Python side),
    per condition and controller, on the full-length tuning scenarios: the base of the
    study's cost estimate (docs/notes/study_cost.md)."""
    import os

    cfg = Config()
    res = {}
    for cond in conditions:
        tunes, _ = condition_files(root, out, cond, cfg)
        for c in study_controllers():
            obj = tune.Objective(binary, c, root / "params" / f"ctl_{c}.ini", root, scenarios=[str(p) for p in tunes],
                                 plants=tuning_plants(cond, root / tune.DEFAULT_PLANT), derived_dir=out / "derived")
            t0 = os.times()
            for _ in range(repeats):
                obj.evaluate({}, workers=1)
            t1 = os.times()
            run_cpu = (t1.children_user + t1.children_system - t0.children_user - t0.children_system) / repeats
            py_cpu = (t1.user + t1.system - t0.user - t0.system) / repeats
            n = tune.budget_for(len(tune.SPACES[c]))
            res[(cond, c)] = (run_cpu, py_cpu, n)
            log(f"{cond:10s} {c:6s} {len(obj.runs)} runs per J: runner {run_cpu:.3f} s + Python {py_cpu:.3f} s CPU "
                f"per J; full budget {n} evaluations = {n * (run_cpu + py_cpu):.0f} CPU s")
    return res


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/host/assg_sil")
    ap.add_argument("--out", default="results")
    ap.add_argument("--small", action="store_true", help="the small configuration (tests), see SMALL")
    ap.add_argument("--scheduler", default=None, help="tcp://HOST:8786 of a running dask scheduler")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default 2)")
    ap.add_argument("--conditions", nargs="+", default=None, choices=CONDITIONS)
    ap.add_argument("--controllers", nargs="+", default=None, choices=silrun.CONTROLLERS)
    ap.add_argument("--seeds", nargs="+", type=int, default=None)
    ap.add_argument("--budget", type=int, default=None,
                    help="evaluations per tuning run (default: --budget-per-param per parameter, raised where the "
                         "seeds disagree)")
    ap.add_argument("--budget-per-param", type=int, default=None,
                    help=f"evaluations per tuned parameter (default {tune.BUDGET_PER_PARAM})")
    ap.add_argument("--check-per-param", type=int, default=None,
                    help=f"the convergence check's Powell evaluations per parameter (default {CHECK_PER_PARAM}; "
                         "0: no check)")
    ap.add_argument("--plant", default="params/eha_default.ini")
    ap.add_argument("--cache", default=None,
                    help="the cell cache: a cell (condition x controller x seed) whose key is there is not tuned "
                         "again (default build/study-cache in the repository)")
    ap.add_argument("--no-cache", action="store_true", help="tune every cell (and store nothing)")
    ap.add_argument("--study-dir", default=None, help=f"the condition files (default {STUDY_DIR})")
    ap.add_argument("--cost", action="store_true",
                    help="only measure the CPU cost of one evaluation of J per condition and controller")
    args = ap.parse_args(argv)
    root = silrun.repo_root()
    if args.cost:
        measure_cost(Path(args.bin).resolve(), root, Path(args.out).resolve() / "cost",
                     args.conditions or ("nominal", "delay_10ms"), log=_log)
        return 0
    base = Config(**SMALL) if args.small else Config()
    cfg = Config(
        conditions=tuple(args.conditions or base.conditions),
        controllers=tuple(x for x in study_controllers() if x in (args.controllers or base.controllers)),
        seeds=tuple(args.seeds or base.seeds),
        budget=args.budget if args.budget is not None else base.budget,
        duration_s=base.duration_s,
        budget_per_param=args.budget_per_param or base.budget_per_param,
        check_per_param=args.check_per_param if args.check_per_param is not None else base.check_per_param,
    )

    def absp(p):
        q = Path(p)
        return q if q.is_absolute() else (Path.cwd() / q).resolve()

    cluster = Cluster(args.scheduler, args.workers or silrun.default_workers())
    try:
        cache = None if args.no_cache else absp(args.cache) if args.cache else root / "build" / "study-cache"
        run_study(absp(args.bin), root, absp(args.out), cfg, cluster, absp(args.plant), cache_dir=cache,
                  study_dir=absp(args.study_dir) if args.study_dir else None)
    except (silrun.SilError, OSError, ValueError) as exc:
        print(f"assg-study: {exc}", file=sys.stderr)
        return 1
    finally:
        cluster.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
