"""Randomised robustness sweep: ASSG against the baselines on N seeded random scenarios.

    python -m assg_tools.sweep --bin build/host/assg_sil --n 200 --out results

Each scenario (results/sweep/scen_NNN.ini, the runner reads files) draws:
- bulk modulus: the plant file's value times U(0.7, 1.3)       ([plant] fluid.bulk_modulus_pa)
- moving mass: U(10, 50) kg                                    ([plant] mechanics.mass_kg)
  (the box tune.BULK_MODULUS_FACTOR x tune.MASS_KG; the tuner's objective includes its
  slowest corner)
- load: constant U(0, 245) N, or (half of the scenarios) a random piecewise-linear
  profile of 3 to 6 points in [0, 245] N
- a sine reference around mid-stroke, 0.25 m + A sin(2 pi f t), f log-uniform in
  [0.1, 2] Hz, A uniform in [0.02 m, A_max] with A_max = min(0.2 m, v_max / (2 pi f)):
  the reference stays inside [0.05, 0.45] m and its peak speed below v_max = 40 % of
  what the controllers' speed limit u_max_rpm gives through the pump (Kv = D / A_H)
- sensor noise: 1 um quantisation, white noise U(0, 20) um std, 50 Hz sine U(0, 20) um
- duration 2/f clipped to [4, 10] s, 1 ms control period, seed 1000 + NNN.
All four controllers run each scenario (float build, params/ctl_<controller>.ini).
Writes results/sweep.csv, results/sweep.png and results/sweep.md.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from . import linear, silrun
from .silrun import PAPER_CONTROLLERS as CONTROLLERS  # the sweep compares the paper's four
from .silrun import SilError, SilJob
from .tune import BULK_MODULUS_FACTOR, MASS_KG, read_ini_flat

BASELINES = ("pid", "fpid", "smcpid")
LABEL = {"pid": "PID", "fpid": "FPID", "smcpid": "SMCPID", "assg": "ASSG"}
OFFSET_M = 0.25
REF_LO_M, REF_HI_M = 0.05, 0.45
SPEED_FRACTION = 0.4


def draw_scenarios(n: int, seed: int, beta0: float, kv_m_s_per_rpm: float, u_max_rpm: float,
                   duration_max_s: float = 10.0) -> list[dict]:
    rng = np.random.default_rng(seed)
    v_max = SPEED_FRACTION * u_max_rpm * kv_m_s_per_rpm
    a_geom = min(OFFSET_M - REF_LO_M, REF_HI_M - OFFSET_M)
    out = []
    for i in range(n):
        beta = beta0 * rng.uniform(*BULK_MODULUS_FACTOR)
        mass = rng.uniform(*MASS_KG)
        f = 10.0 ** rng.uniform(math.log10(0.1), math.log10(2.0))
        a_max = min(a_geom, v_max / (2.0 * math.pi * f))
        amp = rng.uniform(0.02, a_max)
        dur = float(np.clip(2.0 / f, 4.0, duration_max_s))
        if rng.uniform() < 0.5:
            lvl = rng.uniform(0.0, 245.0)
            points = [(0.0, lvl)]
            kind = "constant"
        else:
            k = int(rng.integers(3, 7))
            ts = np.sort(rng.uniform(0.0, dur, size=k))
            ts[0] = 0.0
            points = [(float(t), float(rng.uniform(0.0, 245.0))) for t in ts]
            kind = "piecewise"
        white = rng.uniform(0.0, 20e-6)
        sine = rng.uniform(0.0, 20e-6)
        loads = np.array([p[1] for p in points])
        out.append(
            dict(
                id=i,
                bulk_modulus_pa=beta,
                mass_kg=mass,
                freq_hz=f,
                amp_m=amp,
                peak_speed_m_s=2.0 * math.pi * f * amp,
                duration_s=dur,
                load_kind=kind,
                load_points=points,
                load_mean_n=float(loads.mean()),
                load_max_n=float(loads.max()),
                white_std_m=white,
                sine_noise_m=sine,
                seed=1000 + i,
            )
        )
    return out


def scenario_text(s: dict) -> str:
    pts = " ".join(f"{t:.4g}:{f:.5g}" for t, f in s["load_points"])
    return f"""; Randomised sweep scenario {s['id']:03d} (python -m assg_tools.sweep).
[scenario]
name = sweep_{s['id']:03d}
duration_s = {s['duration_s']:.6g}
control_period_us = 1000
seed = {s['seed']}

[trajectory]
shape = sine
offset_m = {OFFSET_M}
amplitude_m = {s['amp_m']:.6g}
frequency_hz = {s['freq_hz']:.6g}
phase_rad = 0

[load]
points = {pts}

[noise]
quantisation_m = 1e-6
white_std_m = {s['white_std_m']:.6g}
sine_amp_m = {s['sine_noise_m']:.6g}
sine_freq_hz = 50

[plant]
fluid.bulk_modulus_pa = {s['bulk_modulus_pa']:.6g}
mechanics.mass_kg = {s['mass_kg']:.6g}
"""


CSV_COLS = (
    "id", "file", "bulk_modulus_pa", "mass_kg", "freq_hz", "amp_m", "peak_speed_m_s", "duration_s",
    "load_kind", "load_mean_n", "load_max_n", "white_std_m", "sine_noise_m",
) + tuple(f"rmse_{c}_m" for c in CONTROLLERS) + tuple(f"maxerr_{c}_m" for c in CONTROLLERS) + tuple(
    f"stable_{c}" for c in CONTROLLERS
) + tuple(f"flag_{c}" for c in CONTROLLERS) + tuple(f"ratio_assg_{b}" for b in BASELINES)  # fmt: skip

#: a run counts as "lost" (the loop went unstable or left the measurement range) if it
#: failed, reported step errors (the controller's range check of y), or its largest
#: error exceeded this
LOST_MAX_ERR_M = 0.05


def run_row(r: dict | SilError) -> dict:
    """rmse, max error, stability flag and the flag text of one run."""
    if isinstance(r, SilError) or r is None:
        return {"rmse": math.nan, "maxerr": math.nan, "stable": 0, "flag": "failed"}
    fl = []
    if int(r["saturations"]) > 0:
        fl.append(f"sat{r['saturations']}")
    if int(r["step_errors"]) > 0:
        fl.append(f"err{r['step_errors']}")
    stable = int(r["step_errors"]) == 0 and float(r["max_abs_err_m"]) < LOST_MAX_ERR_M
    if not stable and not fl:
        fl.append("maxerr")
    return {"rmse": float(r["rmse_m"]), "maxerr": float(r["max_abs_err_m"]), "stable": int(stable),
            "flag": "+".join(fl)}


def summarise(rows: Sequence[dict]) -> dict:
    """Per baseline: how often ASSG is better (a lost run loses to a kept one; both
    lost: neither is better), and RMSE(ASSG)/RMSE(baseline) over the scenarios where
    both kept the loop."""
    out: dict = {}
    for b in BASELINES:
        wins = losses = both_lost = 0
        ratios = []
        worst, worst_id = -math.inf, -1
        for row in rows:
            sa, sb = row["stable_assg"], row[f"stable_{b}"]
            if sa and sb:
                r = row["rmse_assg_m"] / row[f"rmse_{b}_m"]
                ratios.append(r)
                wins += r < 1.0
                losses += r >= 1.0
                if r > worst:
                    worst, worst_id = r, row["id"]
            elif sa and not sb:
                wins += 1
            elif sb and not sa:
                losses += 1
            else:
                both_lost += 1
        r = np.array(ratios)
        n = len(rows)
        out[b] = dict(
            n=n, wins=wins, losses=losses, both_lost=both_lost, n_ratio=len(r),
            median=float(np.median(r)) if len(r) else math.nan,
            p10=float(np.percentile(r, 10)) if len(r) else math.nan,
            p90=float(np.percentile(r, 90)) if len(r) else math.nan,
            worst=worst if len(r) else math.nan, worst_id=worst_id,
        )  # fmt: skip
    out["lost"] = {c: int(sum(1 for row in rows if not row[f"stable_{c}"])) for c in CONTROLLERS}
    out["failed"] = {c: int(sum(1 for row in rows if row[f"flag_{c}"] == "failed")) for c in CONTROLLERS}
    return out


def render_md(rows: Sequence[dict], summ: dict, header: Sequence[str]) -> str:
    lines = ["# Randomised sweep: ASSG against the baselines", ""]
    lines += list(header) + [""]
    lines.append(
        f"A run is *lost* if the runner failed, the controller reported step errors (its measurement range "
        f"check), or the largest tracking error exceeded {LOST_MAX_ERR_M * 1e3:.0f} mm: the loop went unstable. "
        f"Lost runs per controller: " + ", ".join(f"{LABEL[c]} {summ['lost'][c]}" for c in CONTROLLERS)
        + " of " + str(len(rows)) + " (runner failures: "
        + ", ".join(f"{LABEL[c]} {summ['failed'][c]}" for c in CONTROLLERS) + ")."
    )
    lines.append("")
    lines += [
        "| baseline | scenarios | ASSG better | ASSG worse | both lost | RMSE ratio ASSG/baseline, both kept: "
        "n | median | 10 % .. 90 % | worst (scenario) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for b in BASELINES:
        s = summ[b]
        wid = f"scen_{s['worst_id']:03d}" if s["worst_id"] >= 0 else "-"
        lines.append(
            f"| {LABEL[b]} | {s['n']} | {s['wins']} ({100 * s['wins'] / max(1, s['n']):.0f} %) | {s['losses']} "
            f"| {s['both_lost']} | {s['n_ratio']} | {s['median']:.3f} | {s['p10']:.3f} .. {s['p90']:.3f} "
            f"| {s['worst']:.3f} ({wid}) |"
        )
    lines.append("")
    lines.append("ASSG better: smaller RMSE with both loops kept, or ASSG kept its loop and the baseline lost it.")
    lines.append("")
    for b in BASELINES:
        s = summ[b]
        if s["losses"] > 0:
            lines.append(
                f"- ASSG does not beat {LABEL[b]} in {s['losses']} of {s['n']} scenarios"
                + (f" (median RMSE ratio {s['median']:.3f} where both kept the loop)." if s["n_ratio"] else ".")
            )
    lost_any = [c for c in CONTROLLERS if summ["lost"][c]]
    if lost_any:
        lines.append(
            "- The controllers, tuned on the nominal plant, lose the loop on part of the randomised plants "
            "(where: lower left panel of sweep.png; per scenario: the stable_* columns of sweep.csv): " + ", ".join(
                f"{LABEL[c]} {summ['lost'][c]}" for c in lost_any) + "."
        )
    lines.append("")
    return "\n".join(lines)


def plot(rows: Sequence[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = {"pid": "tab:blue", "fpid": "tab:orange", "smcpid": "tab:green", "assg": "tab:red"}
    f = np.array([r["freq_hz"] for r in rows])
    m = np.array([r["mass_kg"] for r in rows])
    be = np.array([r["bulk_modulus_pa"] for r in rows]) * 1e-9
    fig, axs = plt.subplots(2, 2, figsize=(10, 7.5))
    for b in BASELINES:
        r = np.array([row[f"ratio_assg_{b}"] for row in rows], dtype=float)
        axs[0, 0].scatter(f, r, s=9, color=col[b], alpha=0.7, label=f"ASSG / {LABEL[b]}")
        axs[0, 1].scatter(m, r, s=9, color=col[b], alpha=0.7, label=f"ASSG / {LABEL[b]}")
        ok = np.isfinite(r) & (r > 0)
        if ok.any():
            axs[1, 1].hist(np.log10(r[ok]), bins=30, histtype="step", color=col[b], label=f"ASSG / {LABEL[b]}")
    some = any(np.isfinite(row[f"ratio_assg_{b}"]) and row[f"ratio_assg_{b}"] > 0 for row in rows for b in BASELINES)
    for ax, xl in ((axs[0, 0], "reference frequency [Hz]"), (axs[0, 1], "moving mass [kg]")):
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        if not some:
            ax.set_ylim(0.5, 2.0)  # no ratio (every run lost): an empty log axis around 1
        ax.set_xlabel(xl)
        ax.set_ylabel("RMSE ratio ASSG / baseline (both kept)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axs[0, 0].set_xscale("log")
    if not some:
        axs[0, 0].set_xlim(0.5 * float(np.min(f)), 2.0 * float(np.max(f)))  # no point sets the log x range
    ax = axs[1, 0]
    ax.scatter(m, be, s=6, color="0.8", label="all scenarios")
    marks = {"pid": "o", "fpid": "s", "smcpid": "^", "assg": "x"}
    for c in CONTROLLERS:
        lost = np.array([not row[f"stable_{c}"] for row in rows])
        if lost.any():
            ax.scatter(m[lost], be[lost], s=28, marker=marks[c], facecolors="none" if c != "assg" else col[c],
                       edgecolors=col[c] if c != "assg" else None, label=f"{LABEL[c]} lost the loop ({lost.sum()})")
    ax.set_xlabel("moving mass [kg]")
    ax.set_ylabel("bulk modulus [GPa]")
    ax.set_title("lost runs (unstable or out of range)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    axs[1, 1].axvline(0.0, color="k", lw=0.8)
    axs[1, 1].set_xlabel("log10 RMSE ratio ASSG / baseline (< 0: ASSG better)")
    axs[1, 1].set_ylabel("scenarios")
    axs[1, 1].grid(True, alpha=0.3)
    axs[1, 1].legend(fontsize=8)
    fig.suptitle(f"Randomised sweep, {len(rows)} scenarios (float build)")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _shown(p: Path, root: Path) -> str:
    """A path as the report shows it: relative to the repository root where it is inside it."""
    try:
        return str(Path(p).resolve().relative_to(root))
    except ValueError:
        return str(p)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-sweep", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/host/assg_sil")
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--out", default="results")
    ap.add_argument("--params-dir", default="params")
    ap.add_argument("--plant", default="params/eha_default.ini")
    ap.add_argument("--duration-max", type=float, default=10.0, help="longest scenario [s]")
    ap.add_argument("--root", default=None)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    root = Path(args.root).resolve() if args.root else silrun.repo_root()

    def absp(p, base=Path.cwd()):
        q = Path(p)
        return q if q.is_absolute() else (base / q).resolve()

    binary, out = absp(args.bin), absp(args.out)
    params_dir = absp(args.params_dir, root)
    plant_file = absp(args.plant, root)
    try:
        phys = linear.read_plant_physics(plant_file)
        u_max = min(read_ini_flat(params_dir / f"ctl_{c}.ini")["loop.u_max_rpm"] for c in CONTROLLERS)
    except (OSError, ValueError, KeyError) as exc:
        print(f"assg-sweep: {exc}", file=sys.stderr)
        return 1
    scen = draw_scenarios(args.n, args.seed, phys.beta_pa, phys.kv_mm_s_per_rpm() * 1e-3, u_max, args.duration_max)
    sdir = out / "sweep"
    sdir.mkdir(parents=True, exist_ok=True)
    for s in scen:
        p = sdir / f"scen_{s['id']:03d}.ini"
        p.write_text(scenario_text(s), encoding="utf-8")
        s["file"] = str(p.relative_to(out.parent)) if out.parent in p.parents else str(p)
        s["path"] = p
    jobs = [
        SilJob(scenario=s["path"], controller=c, params=params_dir / f"ctl_{c}.ini", plant=plant_file,
               tag=(s["id"], c))
        for s in scen
        for c in CONTROLLERS
    ]
    t0 = time.perf_counter()
    n = len(jobs)
    state = {"done": 0, "last": 0.0}

    def on_done(i, job, res, err):
        state["done"] += 1
        now = time.perf_counter() - t0
        if now - state["last"] > 5.0 or state["done"] == n:
            state["last"] = now
            eta = now / state["done"] * (n - state["done"])
            print(f"  sweep: {state['done']:4d}/{n} runs, {now:5.0f} s elapsed, ETA {eta:4.0f} s", flush=True)

    results = silrun.run_many(binary, jobs, workers=args.workers, root=root, on_done=on_done, raise_errors=False)
    by = {job.tag: r for job, r in zip(jobs, results)}
    rows = []
    for s in scen:
        row = {k: s[k] for k in CSV_COLS if k in s}
        for c in CONTROLLERS:
            rr = run_row(by[(s["id"], c)])
            row[f"rmse_{c}_m"] = rr["rmse"]
            row[f"maxerr_{c}_m"] = rr["maxerr"]
            row[f"stable_{c}"] = rr["stable"]
            row[f"flag_{c}"] = rr["flag"]
        for b in BASELINES:
            a, v = row["rmse_assg_m"], row[f"rmse_{b}_m"]
            ok = row["stable_assg"] and row[f"stable_{b}"]
            row[f"ratio_assg_{b}"] = a / v if ok and v > 0 else math.nan
        rows.append(row)
    with open(out / "sweep.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLS, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in row.items()})
    summ = summarise(rows)
    header = [
        f"{args.n} scenarios, seed {args.seed}, drawn as described in `tools/assg_tools/sweep.py` and docs/sil.md; "
        f"files in `{_shown(sdir, root)}/`, per-scenario numbers in `{_shown(out / 'sweep.csv', root)}`, figure "
        f"`{_shown(out / 'sweep.png', root)}`. Float build, parameter files `{args.params_dir}/ctl_<controller>.ini`, "
        f"plant `{_shown(plant_file, root)}`. {time.perf_counter() - t0:.0f} s of runs."
    ]
    md = render_md(rows, summ, header)
    (out / "sweep.md").write_text(md, encoding="utf-8")
    plot(rows, out / "sweep.png")
    print(md)
    print(f"sweep: done in {time.perf_counter() - t0:.0f} s; wrote {out / 'sweep.csv'}, {out / 'sweep.md'}, {out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
