"""Figures of the SIL comparison, from the runner's CSVs (numpy + matplotlib, Agg).

Per trajectory T (results/csv/<T>_<controller>_<build>.csv):

- results/T_tracking.png   reference and the four positions; second panel zoomed
- results/T_error.png      tracking error of the four (float), and ASSG float vs fixed
- results/T_sgp.png        ASSG: GM1's predicted vs measured position, and the SGP
                           residual (prediction error, eq. 34) with the step delta
- results/T_gains.png      ASSG: adaptive kp, ki, kd (eq. 21) with the adaptation bounds
- results/T_command.png    ASSG motor speed command (and the baselines, thin)
- results/T_load.png       load force profile (the scenario's pneumatic load + pulses not
                           included: the CSV holds the load profile only)
- results/T_pressures.png  ASSG chamber pressures (head and rod side)

and the same tracking, error and command figures for issue 20's baselines (PID_FF, ASSG_FF,
ADRC, SMITHPID, with PID and ASSG for reference): results/T_baselines_{tracking,error,command}.png.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Sequence

import numpy as np

from .ini_text import read_ini

CONTROLLERS = ("pid", "fpid", "smcpid", "assg")
#: the baselines' figures: issue 20's four, with PID and ASSG for reference
BASELINE_FIGURES = ("pid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid")
LABEL = {"pid": "PID", "fpid": "FPID", "smcpid": "SMCPID", "assg": "ASSG", "pid_ff": "PID_FF", "assg_ff": "ASSG_FF",
         "adrc": "ADRC", "smithpid": "SMITHPID"}
COLOR = {"pid": "tab:blue", "fpid": "tab:orange", "smcpid": "tab:green", "assg": "tab:red", "pid_ff": "tab:cyan",
         "assg_ff": "tab:purple", "adrc": "tab:olive", "smithpid": "tab:gray"}
STYLE = {"pid": "-", "fpid": "-", "smcpid": "-", "assg": "--", "pid_ff": "-", "assg_ff": "--", "adrc": "-",
         "smithpid": ":"}
DPI = 150

CSV_COLUMNS = (
    "t_s", "ref_m", "pos_m", "err_m", "u_rpm", "p_h_bar", "p_r_bar", "load_n",
    "pred_m", "pred_err_m", "kp", "ki", "kd", "delta",
)  # fmt: skip


def load_csv(path: str | Path) -> dict[str, np.ndarray]:
    """One runner CSV as {column: array}."""
    with open(path, encoding="utf-8") as f:
        head = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(head):
        raise ValueError(f"{path}: {data.shape[1]} columns for a header of {len(head)}")
    return {h: data[:, i] for i, h in enumerate(head)}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": DPI, "savefig.dpi": DPI, "axes.grid": True, "grid.alpha": 0.35,
                         "font.size": 9, "legend.fontsize": 8, "lines.linewidth": 1.0})
    return plt


def zoom_window(t: np.ndarray, ref: np.ndarray, width_s: float = 1.0) -> tuple[float, float]:
    """A window of width_s around the first reference maximum after 20 % of the run
    (where the sine turns or the trapezoid reaches its top), inside the run."""
    t0 = t[0] + 0.2 * (t[-1] - t[0])
    m = t >= t0
    if not np.any(m):
        return float(t[0]), float(t[-1])
    tt, rr = t[m], ref[m]
    dr = np.diff(rr)
    # first index where the reference stops rising (a turn or the start of a hold)
    k = np.nonzero((dr[:-1] > 0) & (dr[1:] <= 0))[0]
    tc = float(tt[k[0] + 1]) if len(k) else float(tt[int(np.argmax(rr))])
    a = max(float(t[0]), tc - width_s / 2)
    b = min(float(t[-1]), a + width_s)
    return a, b


def read_adapt_bounds(params_file: Path) -> dict[str, tuple[float, float]]:
    try:
        cp = read_ini(params_file)
        return {g: (float(cp["adapt"][f"{g}_min"]), float(cp["adapt"][f"{g}_max"])) for g in ("kp", "ki", "kd")}
    except (OSError, KeyError, ValueError):
        return {}


def plot_tracking(plt, runs, controllers, t, ref, title, save) -> None:
    """The reference and the positions of ``controllers`` (float build), with a zoom panel."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), gridspec_kw={"height_ratios": [3, 2]})
    za, zb = zoom_window(t, ref)
    for ax in (ax1, ax2):
        ax.plot(t, ref * 1e3, color="k", lw=1.6, label="reference")
        for c in controllers:
            r = runs.get((c, "float"))
            if r is not None:
                ax.plot(r["t_s"], r["pos_m"] * 1e3, STYLE[c], color=COLOR[c], label=LABEL[c])
        ax.set_ylabel("piston position [mm]")
    ax1.axvspan(za, zb, color="0.85", zorder=0)
    ax1.set_title(f"Position tracking, {title} (float build)")
    ax1.legend(loc="upper right", ncol=5)
    m = (t >= za) & (t <= zb)
    ax2.set_xlim(za, zb)
    lo, hi = [], []
    for c in controllers:
        r = runs.get((c, "float"))
        if r is not None:
            mm = (r["t_s"] >= za) & (r["t_s"] <= zb)
            lo.append(np.min(r["pos_m"][mm]))
            hi.append(np.max(r["pos_m"][mm]))
    lo.append(np.min(ref[m]))
    hi.append(np.max(ref[m]))
    pad = 0.1 * (max(hi) - min(lo)) + 1e-4
    ax2.set_ylim((min(lo) - pad) * 1e3, (max(hi) + pad) * 1e3)
    ax2.set_title(f"zoom: {za:.2f} s to {zb:.2f} s")
    ax2.set_xlabel("time [s]")
    save(fig)


def plot_error(plt, runs, controllers, title, both_builds_of, save) -> None:
    """The tracking error of ``controllers`` (float), and ``both_builds_of`` in both builds."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for c in controllers:
        r = runs.get((c, "float"))
        if r is not None:
            ax1.plot(r["t_s"], r["err_m"] * 1e3, color=COLOR[c], label=LABEL[c], lw=0.8)
    ax1.set_ylabel("error r - y [mm]")
    ax1.set_title(f"Tracking error, {title} (float build)")
    ax1.legend(loc="upper right", ncol=4)
    name = LABEL[both_builds_of]
    for b, col, lw in (("float", COLOR[both_builds_of], 1.4), ("fixed", "tab:purple", 0.6)):
        r = runs.get((both_builds_of, b))
        if r is not None:
            ax2.plot(r["t_s"], r["err_m"] * 1e3, color=col, label=f"{name} {b}", lw=lw)
    ax2.set_ylabel("error r - y [mm]")
    ax2.set_xlabel("time [s]")
    ax2.set_title(f"{name}: float and fixed-point builds")
    ax2.legend(loc="upper right")
    save(fig)


def plot_baselines(out: str | Path, trajectory: str) -> list[Path]:
    """Issue 20's baselines beside PID and ASSG: tracking, error (PID_FF in both builds) and command."""
    plt = _plt()
    out = Path(out)
    runs = {}
    for c in BASELINE_FIGURES:
        for b in ("float", "fixed"):
            p = out / "csv" / f"{trajectory}_{c}_{b}.csv"
            if p.is_file():
                runs[(c, b)] = load_csv(p)
    if not any(c not in CONTROLLERS and b == "float" for c, b in runs):
        return []
    files: list[Path] = []
    any_run = next(v for (c, b), v in runs.items() if b == "float")
    title = f"{trajectory} reference, issue 20's baselines"

    def save(fig, what):
        p = out / f"{trajectory}_baselines_{what}.png"
        fig.savefig(p, bbox_inches="tight")
        plt.close(fig)
        files.append(p)

    plot_tracking(plt, runs, BASELINE_FIGURES, any_run["t_s"], any_run["ref_m"], title,
                  lambda fig: save(fig, "tracking"))
    plot_error(plt, runs, BASELINE_FIGURES, title, "pid_ff", lambda fig: save(fig, "error"))
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for c in BASELINE_FIGURES:
        r = runs.get((c, "float"))
        if r is not None:
            ax.plot(r["t_s"], r["u_rpm"], color=COLOR[c], lw=0.5 if c in CONTROLLERS else 0.8,
                    alpha=0.6 if c in CONTROLLERS else 1.0, label=LABEL[c])
    ax.set_ylabel("motor speed command [rpm]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"Motor speed command, {title}")
    ax.legend(loc="upper right", ncol=3)
    save(fig, "command")
    return files


def plot_trajectory(out: str | Path, trajectory: str, params_dir: str | Path | None = None) -> list[Path]:
    """Every figure of one trajectory; returns the files written."""
    plt = _plt()
    out = Path(out)
    csv_dir = out / "csv"
    runs = {}
    for c in CONTROLLERS:
        for b in ("float", "fixed"):
            p = csv_dir / f"{trajectory}_{c}_{b}.csv"
            if p.is_file():
                runs[(c, b)] = load_csv(p)
    if not any(b == "float" for _, b in runs):
        return []
    files: list[Path] = []
    any_run = next(v for (c, b), v in runs.items() if b == "float")
    t = any_run["t_s"]
    ref = any_run["ref_m"]
    title = f"{trajectory} reference"

    def save(fig, what):
        p = out / f"{trajectory}_{what}.png"
        fig.savefig(p, bbox_inches="tight")
        plt.close(fig)
        files.append(p)

    plot_tracking(plt, runs, CONTROLLERS, t, ref, title, lambda fig: save(fig, "tracking"))
    plot_error(plt, runs, CONTROLLERS, title, "assg", lambda fig: save(fig, "error"))

    a = runs.get(("assg", "float"))
    if a is not None:
        # SGP prediction
        fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        ax1.plot(a["t_s"], a["pos_m"] * 1e3, color="k", label="position y")
        ax1.plot(a["t_s"], a["pred_m"] * 1e3, "--", color="tab:red", label="GM1 prediction y(k+delta)")
        ax1.set_ylabel("position [mm]")
        ax1.set_title(f"ASSG smart grey predictor, {title}")
        ax1.legend(loc="upper right")
        ax2.plot(a["t_s"], a["pred_err_m"] * 1e6, color="tab:red", lw=0.7)
        ax2.set_ylabel("SGP residual y - y(k|k-1) [um]")
        ax3.plot(a["t_s"], a["delta"], color="tab:brown", lw=0.8)
        ax3.set_ylabel("prediction step delta [samples]")
        ax3.set_xlabel("time [s]")
        save(fig, "sgp")

        # gains
        bounds = read_adapt_bounds(Path(params_dir) / "ctl_assg.ini") if params_dir else {}
        fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        units = {"kp": "rpm/mm", "ki": "rpm/(mm s)", "kd": "rpm s/mm"}
        for ax, g in zip(axs, ("kp", "ki", "kd")):
            ax.plot(a["t_s"], a[g], color="tab:red", label=f"{g} (float)")
            fx = runs.get(("assg", "fixed"))
            if fx is not None:
                ax.plot(fx["t_s"], fx[g], ":", color="tab:purple", label=f"{g} (fixed)")
            if g in bounds:
                lo_b, hi_b = bounds[g]
                for v in (lo_b, hi_b):
                    ax.axhline(v, color="0.4", ls="--", lw=0.8)
                y0, y1 = min(float(np.min(a[g])), lo_b), max(float(np.max(a[g])), hi_b)
                pad = 0.05 * (y1 - y0) + 1e-12
                ax.set_ylim(y0 - pad, y1 + pad)
                ax.text(0.005, 0.97, f"adaptation bounds [{lo_b:.4g}, {hi_b:.4g}] (dashed)", transform=ax.transAxes,
                        va="top", fontsize=7)
            ax.set_ylabel(f"{g} [{units[g]}]")
            ax.legend(loc="upper right")
        axs[0].set_title(f"ASSG adaptive gains (eq. 21), {title}")
        axs[-1].set_xlabel("time [s]")
        save(fig, "gains")

        # command
        fig, ax = plt.subplots(figsize=(8, 3.8))
        for c in ("pid", "fpid", "smcpid"):
            r = runs.get((c, "float"))
            if r is not None:
                ax.plot(r["t_s"], r["u_rpm"], color=COLOR[c], lw=0.5, alpha=0.6, label=LABEL[c])
        ax.plot(a["t_s"], a["u_rpm"], color="tab:red", lw=0.8, label="ASSG")
        ax.set_ylabel("motor speed command [rpm]")
        ax.set_xlabel("time [s]")
        ax.set_title(f"Motor speed command, {title}")
        ax.legend(loc="upper right", ncol=4)
        save(fig, "command")

        # pressures
        fig, ax = plt.subplots(figsize=(8, 3.8))
        ax.plot(a["t_s"], a["p_h_bar"], color="tab:blue", label="head chamber p_H")
        ax.plot(a["t_s"], a["p_r_bar"], color="tab:orange", label="rod chamber p_R")
        ax.set_ylabel("absolute pressure [bar]")
        ax.set_xlabel("time [s]")
        ax.set_title(f"Chamber pressures with ASSG, {title}")
        ax.legend(loc="upper right")
        save(fig, "pressures")

    # load
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, any_run["load_n"], color="k")
    ax.set_ylabel("load force [N]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"Load force (pneumatic load cylinder), {title}")
    save(fig, "load")
    return files


def _plot_one(args):
    out, t, params_dir = args
    return [str(p) for p in plot_trajectory(out, t, params_dir) + plot_baselines(out, t)]


def plot_all(
    out: str | Path, trajectories: Sequence[str], params_dir: str | Path | None = None, workers: int | None = None
) -> list[Path]:
    """All figures; one process per trajectory (2 at a time)."""
    jobs = [(str(out), t, str(params_dir) if params_dir else None) for t in trajectories]
    n = max(1, min(workers or 2, len(jobs)))
    if n == 1:
        res = [_plot_one(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=n) as pool:
            res = list(pool.map(_plot_one, jobs))
    return [Path(p) for r in res for p in r]
