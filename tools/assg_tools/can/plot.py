"""assg-plot: plots of a recorded run (docs/tools.md).

  assg-plot run.blf                    PNGs next to the log: run_tracking.png, ...
  assg-plot run.csv -o plots/          a decoded CSV (assg-log --decoded) or python-can's CSV
  assg-plot run.log --node 3 --skip 1  node 3, without the first second

Input: any log python-can reads (.blf, .asc, .log, .csv, .trc, ...) or the
decoded CSV of ``assg-log --decoded``.  Output (matplotlib, Agg):
``<prefix>_tracking.png`` (reference and position), ``_error.png``,
``_gains.png`` (kp, ki, kd and the grey-predictor delta) and ``_motor.png``.
It prints the tracking RMSE computed from the Error signal of TelemetryFast
(the ECU's reference minus position, saturated at +-32.767 mm) over each RUN
phase of the log: a phase is a run of Status frames with Mode Run, widened to
the Status frames around it (Status comes at 10 Hz) less the samples there
whose Error is exactly 0 (outside RUN the reference follows the measurement).
A log without Status frames in Run gets the RMSE over the whole log, and says so.
The node is --node, else $ASSG_NODE, else 1; when the log holds other nodes too,
a note on stderr names them (and which have RUN phases).

Exit status: 0 done; 1 the log has no run of the node to plot (no TelemetryFast
frames of it; the error names the nodes the log has), or two ECUs answer as the
node in it (their Status Ticks interleave: nodecheck); 2 usage (no such file, an
unreadable log).  Errors are one line on stderr.

The reference in the log is the ECU's limited one (ecu_ref.h): after a start away from the
shape it joins the commanded shape within a documented time.  ``--commanded SHAPE`` (for
example ``sine:250:100:0.5`` = offset, amplitude [mm], frequency [Hz][, phase rad], or
``hold:LEVEL``) draws the commanded shape beside it, from the first sample of each RUN phase
(the receive times: about 1 ms of jitter), and prints for each phase the RMSE of the position
and of the reference against the commanded shape as well.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from . import busopt, nodecheck
from . import dbc as _dbc
from .decode import is_decoded_csv, iter_log_signals, read_decoded_csv

PROG = "assg-plot"
#: (message, signal) series the plots use
SERIES = {
    "reference": ("TelemetryFast", "Reference"),
    "position": ("TelemetryFast", "Position"),
    "error": ("TelemetryFast", "Error"),
    "motor": ("TelemetryFast", "MotorCmd"),
    "kp": ("ControlGains", "Kp"),
    "ki": ("ControlGains", "Ki"),
    "kd": ("ControlSliding", "Kd"),
    "delta": ("ControlPredictor", "Delta"),
    "mode": ("Status", "Mode"),
}
ERROR_LIMIT_MM = 32.767
#: Status.Mode (VAL_ of the DBC): the decoded CSV writes the names, raw logs give the numbers
MODE_VALUES = {"Init": 0, "Idle": 1, "Run": 2, "Fault": 3}
MODE_RUN = MODE_VALUES["Run"]


def _number(cell) -> float:
    """A signal's value as a number (Status.Mode may come by name)."""
    if isinstance(cell, str) and cell in MODE_VALUES:
        return float(MODE_VALUES[cell])
    return float(cell)


class Run:
    """Time series by message: ``times[msg]`` and ``values[(msg, sig)]`` (numpy arrays)."""

    def __init__(self) -> None:
        self._t: dict[str, list[float]] = {}
        self._v: dict[tuple[str, str], list[float]] = {}
        #: every node in the log: TelemetryFast frames and Status frames in Run, by node
        self.telemetry_by_node: dict[int, int] = {}
        self.run_status_by_node: dict[int, int] = {}
        self.ticks = nodecheck.TickWatch()

    def saw(self, node: int, msg: str, sig: dict) -> None:
        """Count a frame of any node (for the note on the other nodes and the Tick check)."""
        if msg == "TelemetryFast":
            self.telemetry_by_node[node] = self.telemetry_by_node.get(node, 0) + 1
        elif msg == "Status":
            if "Mode" in sig and _number(sig["Mode"]) == MODE_RUN:
                self.run_status_by_node[node] = self.run_status_by_node.get(node, 0) + 1
            if "Tick" in sig:
                self.ticks.add(node, int(_number(sig["Tick"])))

    def add(self, msg: str, t: float, sig: dict) -> None:
        self._t.setdefault(msg, []).append(t)
        for name in {s for m, s in SERIES.values() if m == msg}:
            self._v.setdefault((msg, name), []).append(_number(sig.get(name, np.nan)))

    def series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        msg, sig = SERIES[key]
        t = np.asarray(self._t.get(msg, []), dtype=float)
        v = np.asarray(self._v.get((msg, sig), []), dtype=float)
        return t, v

    def t0(self) -> float | None:
        firsts = [ts[0] for ts in self._t.values() if ts]
        return min(firsts) if firsts else None


def load_run(path: str, node: int = 1, dbc: str | None = None) -> Run:
    run = Run()
    wanted = {m for m, _ in SERIES.values()}
    if is_decoded_csv(path):
        for row in read_decoded_csv(path):
            msg = row.get("message", "")
            if msg not in wanted or not row.get("node", "").isdigit():
                continue
            sig = {}
            for s in [s for _m, s in SERIES.values()] + ["Tick"]:
                cell = row.get(f"{msg}.{s}", "")
                if cell != "":
                    sig[s] = _number(cell)
            run.saw(int(row["node"]), msg, sig)
            if row["node"] == str(node):
                run.add(msg, float(row["time"]), sig)
        return run
    for name, nd, ts, sig in iter_log_signals(path, _dbc.load_db(dbc), wanted):
        run.saw(nd, name, sig)
        if nd == node:
            run.add(name, ts, sig)
    return run


def other_nodes(run: Run, node: int) -> str:
    """The nodes of the log other than ``node``: "3 (1020 TelemetryFast frames, RUN phases)", or ""."""
    nodes = sorted((set(run.telemetry_by_node) | set(run.run_status_by_node)) - {node})
    return ", ".join(f"{n} ({run.telemetry_by_node.get(n, 0)} TelemetryFast frames"
                     + (", with Status in Run" if run.run_status_by_node.get(n) else "") + ")" for n in nodes)


def rmse(error: np.ndarray) -> float:
    e = error[np.isfinite(error)]
    return float(np.sqrt(np.mean(e * e))) if e.size else float("nan")


def run_phases(ts: np.ndarray, mode: np.ndarray, te: np.ndarray, e: np.ndarray) -> list[dict]:
    """The RUN phases of a log and the Error RMSE of each.

    ``ts``, ``mode``: Status frames (time, Mode); ``te``, ``e``: TelemetryFast Error.
    A phase is a maximal run of Status frames in Run, from the Status frame before it
    (or the log's start) to the one after it (or the log's end); the samples between
    that bracket and the phase's first and last Run status count only where Error is
    not exactly 0 (outside RUN the reference follows the measurement: Error 0).
    """
    out: list[dict] = []
    order = np.argsort(ts, kind="stable")
    ts, mode = ts[order], mode[order]
    i, n = 0, ts.size
    while i < n:
        if mode[i] != MODE_RUN:
            i += 1
            continue
        j = i
        while j + 1 < n and mode[j + 1] == MODE_RUN:
            j += 1
        lo = ts[i - 1] if i > 0 else -np.inf
        hi = ts[j + 1] if j + 1 < n else np.inf
        inner = (te >= ts[i]) & (te <= ts[j])
        edge = ((te > lo) & (te < ts[i])) | ((te > ts[j]) & (te < hi))
        keep = inner | (edge & (e != 0.0))
        sel = te[keep]
        out.append({"index": len(out) + 1, "samples": int(sel.size), "rmse_mm": rmse(e[keep]),
                    "t_start_s": float(sel[0]) if sel.size else float(ts[i]),
                    "span_s": float(sel[-1] - sel[0]) if sel.size > 1 else 0.0})
        i = j + 1
    return out


def parse_commanded(text: str):
    """'sine:OFF:AMP:F[:PHASE]' or 'hold:LEVEL' (step and stream too) -> f(t) [mm], t from the start of RUN."""
    parts = text.split(":")
    kind = parts[0].lower()
    try:
        v = [float(x) for x in parts[1:]]
    except ValueError:
        raise ValueError(f"--commanded {text!r}: numbers after the shape's name") from None
    if kind in ("sine", "sin") and len(v) in (3, 4):
        off, amp, f = v[:3]
        ph = v[3] if len(v) == 4 else 0.0
        return lambda t: off + amp * np.sin(2 * np.pi * f * t + ph)
    if kind in ("hold", "step") and len(v) == 1:
        return lambda t: np.full_like(t, v[0], dtype=float)
    raise ValueError(f"--commanded {text!r}: sine:OFFSET:AMPLITUDE:FREQ[:PHASE] or hold:LEVEL (mm, Hz, rad)")


def commanded_stats(phases: list[dict], shape, t: np.ndarray, r: np.ndarray, y: np.ndarray) -> None:
    """Add to each phase the RMSE of the reference and of the position against the commanded shape."""
    for ph in phases:
        start = ph["t_start_s"]
        sel = (t >= start) & (t <= start + ph["span_s"])
        if not np.any(sel):
            continue
        s = shape(t[sel] - start)
        ph["rmse_ref_vs_commanded_mm"] = rmse(r[sel] - s)
        ph["rmse_pos_vs_commanded_mm"] = rmse(y[sel] - s)


def make_plots(run: Run, outdir: Path, prefix: str, skip: float = 0.0,
               commanded=None) -> tuple[list[Path], dict]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = run.t0() or 0.0

    def ser(key: str) -> tuple[np.ndarray, np.ndarray]:
        t, v = run.series(key)
        t = t - t0
        keep = t >= skip
        return t[keep], v[keep]

    outdir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def save(fig, name: str) -> None:
        p = outdir / f"{prefix}_{name}.png"
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    t, r = ser("reference")
    _, y = ser("position")
    te, e = ser("error")
    tsm, mode = ser("mode")
    phases = run_phases(tsm, mode, te, e)
    fig, ax = plt.subplots(figsize=(9, 4))
    if commanded is not None:
        commanded_stats(phases, commanded, t, r, y)
        for i, ph in enumerate(phases):
            start = ph["t_start_s"]
            tt = t[(t >= start) & (t <= start + ph["span_s"])]
            ax.plot(tt, commanded(tt - start), "k--", lw=1.0, label="commanded shape" if i == 0 else None)
    ax.plot(t, r, label="reference (the ECU's, limited)", lw=1.2)
    ax.plot(t, y, label="position", lw=1.0)
    ax.set(xlabel="time [s]", ylabel="mm", title="Tracking")
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, "tracking")
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(te, e, lw=0.9, color="tab:red")
    title = ", ".join(f"RUN {p['index']}: RMSE {p['rmse_mm']:.4g} mm" for p in phases) or \
        f"RMSE {rmse(e):.4g} mm over the log (no RUN phase)"
    ax.set(xlabel="time [s]", ylabel="mm", title=f"Error (reference - position), {title}")
    ax.grid(True, alpha=0.3)
    save(fig, "error")

    fig, axs = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    for ax, key, unit in zip(axs, ("kp", "ki", "kd", "delta"),
                             ("rpm/mm", "rpm/(mm s)", "rpm s/mm", "-")):
        tk, vk = ser(key)
        if tk.size:
            ax.plot(tk, vk, lw=1.0)
        else:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(True, alpha=0.3)
    # ControlPredictor.Delta: the grey-predictor step (ASSG, ASSG_FF), the feedforward or the
    # disturbance estimate in rpm (PID_FF, ADRC), the delay in periods (SMITHPID): the DBC's comment
    axs[0].set_title("Controller gains and Delta (grey-predictor step; PID_FF, ADRC: rpm; SMITHPID: delay)")
    axs[-1].set_xlabel("time [s]")
    save(fig, "gains")

    tm, u = ser("motor")
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(tm, u, lw=0.9, color="tab:green")
    ax.set(xlabel="time [s]", ylabel="rpm", title="Motor command")
    ax.grid(True, alpha=0.3)
    save(fig, "motor")

    stats = {"samples": int(e.size), "rmse_mm": rmse(e),
             "span_s": float(te[-1] - te[0]) if te.size > 1 else 0.0,
             "saturated": int(np.sum(np.abs(e) >= ERROR_LIMIT_MM - 1e-6)),
             "runs": phases}
    return paths, stats


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Plot a recorded assg run.")
    p.add_argument("input", help="log (.blf .asc .log .csv ...) or decoded CSV (assg-log --decoded)")
    p.add_argument("-o", "--outdir", help="output folder (default: the input's folder)")
    p.add_argument("--prefix", help="file name prefix (default: the input's name without suffix)")
    p.add_argument("--node", type=busopt.node_arg, default=busopt.default_node(),
                   help="ECU node id 1..31 (default $ASSG_NODE, else 1)")
    p.add_argument("--skip", type=busopt.nonnegative, default=0.0, help="leave out the first S seconds")
    p.add_argument("--dbc", help="DBC (default $ASSG_DBC or the package's copy)")
    p.add_argument("--commanded", metavar="SHAPE",
                   help="the commanded shape, drawn beside the ECU's limited reference with the RMSE against it: "
                        "sine:OFFSET:AMPLITUDE:FREQ[:PHASE] or hold:LEVEL (mm, Hz, rad; from the start of each RUN)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    src = Path(args.input)
    if not src.is_file():
        print(f"{PROG}: error: no such file: {src}", file=sys.stderr)
        return 2
    try:
        run = load_run(str(src), args.node, args.dbc)
    except Exception as e:
        print(f"{PROG}: error: cannot read {src}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    others = other_nodes(run, args.node)
    if run.series("error")[0].size == 0:
        has = f"; the log has node {others}: pick one with --node" if others else ""
        print(f"{PROG}: error: no TelemetryFast frames of node {args.node} in {src}{has}", file=sys.stderr)
        return 1
    twins = run.ticks.conflicts.get(args.node)
    if twins is not None:
        print(f"{PROG}: error: {src}: {twins}", file=sys.stderr)
        return 1
    if others:
        print(f"{PROG}: note: this is node {args.node}; the log also has node {others} "
              f"(--node or $ASSG_NODE picks one)", file=sys.stderr)
    try:
        commanded = parse_commanded(args.commanded) if args.commanded else None
    except ValueError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    outdir = Path(args.outdir) if args.outdir else src.parent
    prefix = args.prefix or src.name.split(".")[0]
    paths, st = make_plots(run, outdir, prefix, args.skip, commanded)
    for p in paths:
        print(f"wrote {p}")
    sat = f"; {st['saturated']} samples at the signal's +-{ERROR_LIMIT_MM} mm limit" if st["saturated"] else ""
    runs = st["runs"]
    for ph in runs:
        which = f"RUN phase {ph['index']} of {len(runs)}, from {ph['t_start_s']:.2f} s"
        print(f"tracking RMSE (Error signal, {which}, {ph['samples']} samples over {ph['span_s']:.2f} s): "
              f"{ph['rmse_mm']:.6g} mm")
        if "rmse_pos_vs_commanded_mm" in ph:
            print(f"  against the commanded shape: position {ph['rmse_pos_vs_commanded_mm']:.6g} mm, "
                  f"reference {ph['rmse_ref_vs_commanded_mm']:.6g} mm (the limiter's part)")
    if not runs:
        print(f"tracking RMSE (Error signal, whole log: no Status frame with Mode Run, "
              f"{st['samples']} samples over {st['span_s']:.2f} s): {st['rmse_mm']:.6g} mm")
    if sat:
        print(sat[2:])
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
