"""Logs for the identification tests: a closed-loop SIL run (build/host/assg_sil --csv) written as the ECU's
CAN frames (TelemetryFast, Pressures of node 1, encoded with the DBC by cantools, so that the frames carry
the DBC's quantisation: 0.01 mm, 0.1 rpm, 0.01 bar, 0.1 N) into any log format python-can writes.

The SIL's CSV row k is the control tick k: the measured position the controller saw (y_ctl_m, with the
scenario's sensor delay), the command it computed (u_rpm), the chamber pressures and the load at that tick.
The frames get bus-like timestamps: TelemetryFast 0.15 ms after the tick, Pressures 0.35 ms after it, each
with up to +-0.1 ms of seeded jitter.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Callable

import can
import numpy as np

from assg_tools.can import dbc as _dbc


def read_sil_csv(path: str | Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = ("t_s", "y_ctl_m", "u_rpm", "p_h_bar", "p_r_bar", "load_n", "ref_m", "pos_m")
    return {c: np.array([float(r[c]) for r in rows]) for c in cols}


def frames(run: dict[str, np.ndarray], *, every: int = 1, t0: float = 100.0, seed: int = 5,
           pressures: bool = True, edit: Callable[[dict[str, np.ndarray]], None] | None = None) -> list[can.Message]:
    """The frames of the run, TelemetryFast (and Pressures) every ``every`` ticks; ``edit`` may change the
    signals (mm, rpm, bar, N) before they are encoded."""
    db = _dbc.load_db()
    tf = db.get_message_by_name("TelemetryFast")
    pr = db.get_message_by_name("Pressures")
    sig = {"ref_mm": run["ref_m"] * 1e3, "pos_mm": run["y_ctl_m"] * 1e3, "u_rpm": run["u_rpm"].copy(),
           "p_h": run["p_h_bar"].copy(), "p_r": run["p_r_bar"].copy(), "load": run["load_n"].copy()}
    if edit is not None:
        edit(sig)
    rng = np.random.default_rng(seed)
    out = []
    for k in range(0, run["t_s"].size, every):
        t = float(t0 + run["t_s"][k])
        err = float(np.clip(sig["ref_mm"][k] - sig["pos_mm"][k], -32.768, 32.767))
        data = tf.encode({"Reference": float(np.clip(sig["ref_mm"][k], 0, 655.35)),
                          "Position": float(np.clip(sig["pos_mm"][k], 0, 655.35)), "Error": err,
                          "MotorCmd": float(np.clip(sig["u_rpm"][k], -3276.8, 3276.7))})
        out.append(can.Message(timestamp=float(t + 150e-6 + rng.uniform(-1e-4, 1e-4)), arbitration_id=tf.frame_id,
                               is_extended_id=False, data=data, channel=0))
        if pressures:
            data = pr.encode({"HeadSide": float(np.clip(sig["p_h"][k], 0, 655.35)),
                              "RodSide": float(np.clip(sig["p_r"][k], 0, 655.35)),
                              "LoadForce": float(np.clip(sig["load"][k], -3276.8, 3276.7))})
            out.append(can.Message(timestamp=float(t + 350e-6 + rng.uniform(-1e-4, 1e-4)), arbitration_id=pr.frame_id,
                                   is_extended_id=False, data=data, channel=0))
    return out


def write_log(path: str | Path, msgs: list[can.Message]) -> Path:
    path = Path(path)
    with can.Logger(str(path)) as w:
        for m in msgs:
            w.on_message_received(m)
    return path
