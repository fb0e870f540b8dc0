"""``make sil``: the paper's controller comparison (Table 4) on our EHA plant.

    python -m assg_tools.sil_report --bin build/host/assg_sil --out results

Runs the two evaluation scenarios (scenarios/sine.ini as "sinusoid",
scenarios/trapezoid.ini as "trapezoid") for every controller (the paper's four
and issue 20's baselines) with the parameter files params/ctl_<controller>.ini,
in the float and the fixed-point build, over 2 runner processes, with one CSV per
run in results/csv/<trajectory>_<controller>_<build>.csv.  Writes
results/table4.csv (every run), results/table4.md (the paper's four beside the
paper's Table 4, then the baselines in a second table, "Table 4b") and the figures
results/<trajectory>_<what>.png (results/<trajectory>_baselines_<what>.png for
the baselines).  See docs/sil.md.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import re
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from . import silrun, tune
from .silrun import CONTROLLERS, NEW_CONTROLLERS, PAPER_CONTROLLERS, SilJob

#: trajectory name -> evaluation scenario file (never used for tuning)
EVAL_SCENARIOS = {"sinusoid": "scenarios/sine.ini", "trapezoid": "scenarios/trapezoid.ini"}
BUILDS = ("float", "fixed")
LABEL = {"pid": "PID", "fpid": "FPID", "smcpid": "SMCPID", "assg": "ASSG", "pid_ff": "PID_FF", "assg_ff": "ASSG_FF",
         "adrc": "ADRC", "smithpid": "SMITHPID"}
#: issue 20's goal (a benchmark): on the nominal plant PID_FF's RMSE <= GOAL_PID_FF x the PID's, on both trajectories
GOAL_PID_FF = 0.5
#: the second table's ratios: (numerator, denominator), what each says
BASELINE_RATIOS = (
    ("pid_ff", "pid", "the feedforward on the PID (issue 20's goal: <= 0.5)"),
    ("assg_ff", "assg", "the feedforward on ASSG"),
    ("assg_ff", "pid_ff", "ASSG's mechanisms on top of the feedforward"),
    ("assg", "pid_ff", "ASSG without against PID with the feedforward"),
    ("adrc", "pid", "ADRC against the PID"),
    ("smithpid", "pid", "the Smith predictor (the nominal plant has no delay: 1 when it is off)"),
)

#: Table 4 of the paper ("Table 4. Control performance evaluation",
#: shared/reference/000_ca488b401f14fbc0.txt; the RMSE values also in FACTS.md,
#: "Table 4 of the paper"): (RMSE [m], ARE [%]) per case and controller.
PAPER_TABLE4: dict[str, dict[str, tuple[float, float]]] = {
    "sinusoid": {
        "pid": (0.006342, 0.4885),
        "fpid": (0.003605, 0.3140),
        "smcpid": (0.002719, 0.2432),
        "assg": (0.001345, 0.1198),
    },
    "trapezoid": {
        "pid": (0.006105, 0.5019),
        "fpid": (0.002584, 0.2044),
        "smcpid": (0.001841, 0.1612),
        "assg": (0.000901, 0.0798),
    },
}

#: the paper's ordering of RMSE, worst to best
PAPER_ORDER = ("pid", "fpid", "smcpid", "assg")

TABLE_COLUMNS = ("trajectory", "controller", "build", "rmse_m", "are_pct", "max_abs_err_m", "energy_j")


def csv_name(trajectory: str, controller: str, build: str) -> str:
    return f"{trajectory}_{controller}_{build}.csv"


# ------------------------------------------------------------------------ tables
def write_table_csv(rows: Iterable[Mapping], path: str | Path) -> None:
    """results/table4.csv: exactly TABLE_COLUMNS, one row per run."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(TABLE_COLUMNS)
        for r in rows:
            w.writerow([_csv_val(r[c]) for c in TABLE_COLUMNS])


def _csv_val(x) -> str:
    if isinstance(x, float):
        return f"{x:.9g}"
    return str(x)


def index_results(rows: Iterable[Mapping]) -> dict[tuple[str, str, str], Mapping]:
    """(trajectory, controller, build) -> row."""
    return {(r["trajectory"], r["controller"], r["build"]): r for r in rows}


def ordering(rmse: Mapping[str, float]) -> list[str]:
    """Controllers from the largest RMSE to the smallest."""
    return sorted(rmse, key=lambda c: -rmse[c])


def paper_ordering_holds(rmse: Mapping[str, float]) -> bool:
    """True if RMSE(PID) > RMSE(FPID) > RMSE(SMCPID) > RMSE(ASSG), strictly."""
    vals = [rmse[c] for c in PAPER_ORDER]
    return all(a > b for a, b in zip(vals, vals[1:]))


def _mm(x: float, nd: int = 3) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x * 1e3:.{nd}f}"


def _num(x: float | None, fmt: str) -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, fmt)


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not (b > 0):
        return None
    return a / b


def render_markdown(
    rows: Sequence[Mapping],
    *,
    header_lines: Sequence[str] = (),
    trajectories: Sequence[str] = tuple(EVAL_SCENARIOS),
    tuning: Mapping[str, Mapping] | None = None,
    tuning_source: str = "results/tuning.json",
) -> str:
    """The table4.md text from the run results (pure: no I/O).

    Each row needs trajectory, controller, build, rmse_m, are_pct, max_abs_err_m,
    energy_j, saturations, step_errors.  Missing runs show as n/a.
    """
    idx = index_results(rows)

    def get(t, c, b, key):
        r = idx.get((t, c, b))
        return None if r is None else r.get(key)

    out: list[str] = []
    out.append("# Table 4: our SIL results beside the paper's")
    out.append("")
    out.append(
        "Generated by `python -m assg_tools.sil_report` (`make sil`) from the runs of this directory; "
        "nothing in it is typed by hand except the paper's values, which are constants in "
        "`tools/assg_tools/sil_report.py` copied from the paper's Table 4."
    )
    out.append("")
    for h in header_lines:
        out.append(h)
    if header_lines:
        out.append("")
    out.append(
        "RMSE (eq. 42) and ARE (eq. 43) compare the reference with the true piston position over the "
        "whole run; ARE leaves out samples with |reference| < 1 mm (the references stay far from 0). "
        "Lengths in mm (the paper's m values times 1000). `energy` = the pump's hydraulic energy; "
        "`rms du` = RMS change of the motor speed command per 1 ms step; `u hf` = RMS of the command above the "
        "motor's bandwidth 1/(2π τm) = 16 Hz (the runner's `u_hf_rms_rpm`, the chatter term of the tuning "
        "objective); "
        "`sat` = arithmetic saturations counted by the library (float / fixed build); `errors` = control steps "
        "that returned an error status."
    )
    out.append("")

    statements: list[str] = []
    for t in trajectories:
        out.append(f"## {t}")
        out.append("")
        out.append(
            "| controller | RMSE float [mm] | RMSE fixed [mm] | paper RMSE [mm] | ARE float [%] | ARE fixed [%] "
            "| paper ARE [%] | max abs err float [mm] | energy float [J] | rms du float [rpm] | u hf float [rpm] "
            "| sat float / fixed | errors float / fixed |"
        )
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for c in PAPER_CONTROLLERS:
            p_rmse, p_are = PAPER_TABLE4.get(t, {}).get(c, (None, None))
            sat = f"{_num(get(t, c, 'float', 'saturations'), 'd')} / {_num(get(t, c, 'fixed', 'saturations'), 'd')}"
            err = f"{_num(get(t, c, 'float', 'step_errors'), 'd')} / {_num(get(t, c, 'fixed', 'step_errors'), 'd')}"
            out.append(
                f"| {LABEL[c]} | {_mm(get(t, c, 'float', 'rmse_m'))} | {_mm(get(t, c, 'fixed', 'rmse_m'))} "
                f"| {_mm(p_rmse)} | {_num(get(t, c, 'float', 'are_pct'), '.4f')} "
                f"| {_num(get(t, c, 'fixed', 'are_pct'), '.4f')} | {_num(p_are, '.4f')} "
                f"| {_mm(get(t, c, 'float', 'max_abs_err_m'))} | {_num(get(t, c, 'float', 'energy_j'), '.1f')} "
                f"| {_num(get(t, c, 'float', 'du_rms_rpm'), '.2f')} | {_num(get(t, c, 'float', 'u_hf_rms_rpm'), '.2f')} "
                f"| {sat} | {err} |"
            )
        out.append("")

        # ratios
        out.append("RMSE ratios (smaller is better for ASSG):")
        out.append("")
        out.append("| ratio | ours, float | ours, fixed | paper |")
        out.append("|---|---:|---:|---:|")
        for base in ("smcpid", "fpid", "pid"):
            ours_f = _ratio(get(t, "assg", "float", "rmse_m"), get(t, base, "float", "rmse_m"))
            ours_x = _ratio(get(t, "assg", "fixed", "rmse_m"), get(t, base, "fixed", "rmse_m"))
            pap = _ratio(PAPER_TABLE4[t]["assg"][0], PAPER_TABLE4[t][base][0]) if t in PAPER_TABLE4 else None
            out.append(
                f"| ASSG / {LABEL[base]} | {_num(ours_f, '.3f')} | {_num(ours_x, '.3f')} | {_num(pap, '.3f')} |"
            )
        out.append("")

        # ordering
        out.append("Ordering of RMSE, largest first (the paper: PID > FPID > SMCPID > ASSG):")
        out.append("")
        for b in BUILDS:
            rm = {c: get(t, c, b, "rmse_m") for c in PAPER_CONTROLLERS}
            if any(v is None for v in rm.values()):
                out.append(f"- {b}: incomplete (a run is missing)")
                continue
            order = " > ".join(LABEL[c] for c in ordering(rm))
            holds = paper_ordering_holds(rm)
            out.append(f"- {b}: {order}: the paper's ordering **{'holds' if holds else 'does not hold'}**")
        out.append("")

        # fixed / float
        out.append("Fixed-point / float RMSE ratio:")
        out.append("")
        out.append("| " + " | ".join(LABEL[c] for c in PAPER_CONTROLLERS) + " |")
        out.append("|" + "---:|" * len(PAPER_CONTROLLERS))
        out.append(
            "| "
            + " | ".join(
                _num(_ratio(get(t, c, "fixed", "rmse_m"), get(t, c, "float", "rmse_m")), ".4f")
                for c in PAPER_CONTROLLERS
            )
            + " |"
        )
        out.append("")

        # plain statements
        for b in BUILDS:
            a = get(t, "assg", b, "rmse_m")
            if a is None:
                continue
            for base in ("pid", "fpid", "smcpid"):
                v = get(t, base, b, "rmse_m")
                if v is None:
                    continue
                if not a < v:
                    statements.append(
                        f"- **ASSG does not beat {LABEL[base]}** on the {t} ({b} build): RMSE {_mm(a)} mm "
                        f"against {_mm(v)} mm (ratio {a / v:.3f})."
                    )
        for b in BUILDS:
            for c in CONTROLLERS:
                s = get(t, c, b, "saturations")
                e = get(t, c, b, "step_errors")
                if (s or 0) > 0 or (e or 0) > 0:
                    statements.append(
                        f"- {LABEL[c]} on the {t} ({b} build): {s} arithmetic saturations, {e} step errors."
                    )

    out.extend(render_baselines(get, trajectories, statements))

    if tuning:
        out.append(f"## Tuning ({tuning_source})")
        out.append("")
        out.append(
            "Every controller tuned by the same procedure (docs/sil.md, Tuning) on the tuning scenarios "
            "`scenarios/tune_multisine.ini` and `scenarios/tune_trapezoid.ini`, each on the nominal plant and on "
            "the slow corner of the sweep's plant box (bulk modulus × 0.7, 50 kg); J = the mean over those runs of "
            "RMSE + Kv·τm · u hf, plus a penalty for a nominal run whose RMSE moves by more than 0.1 % with half "
            "the plant sub-step and for a fixed-build check run (saturations, more than 0.5 % from float); float "
            "build. Mean RMSE and u hf of the tuned parameters on each tuning plant:"
        )
        out.append("")
        out.append("| controller | parameters tuned | budget | seed | evaluations | J initial file [mm] | J tuned [mm] "
                   "| J tuned, fixed build [mm] | RMSE nominal / slow [mm] | u hf nominal / slow [rpm] |")
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for c in CONTROLLERS:
            t = tuning.get(c)
            if not t:
                out.append(f"| {LABEL[c]} | not tuned | | | | | | | | |")
                continue
            if t.get("not_this_file"):
                out.append(f"| {LABEL[c]} | another file: {t['not_this_file']} | | | | | | | | |")
                continue
            parts = t.get("J_tuned_parts") or {}
            nom, slow = parts.get("nominal", {}), parts.get("slow", {})
            out.append(
                f"| {LABEL[c]} | {len(t.get('space') or t.get('tuned', {}))} | {t.get('budget')} | {t.get('seed')} | {t.get('evaluations')} "
                f"| {_mm(t.get('J_initial_file_m'), 4)} | {_mm(t.get('J_tuned_m'), 4)} | {_mm(t.get('J_fixed_m'), 4)} "
                f"| {_mm(nom.get('rmse_m'))} / {_mm(slow.get('rmse_m'))} "
                f"| {_num(nom.get('u_hf_rms_rpm'), '.2f')} / {_num(slow.get('u_hf_rms_rpm'), '.2f')} |"
            )
        gm = None if (tuning.get("assg") or {}).get("not_this_file") else (tuning.get("assg") or {}).get("gain_margin_db")
        if gm is not None:
            out.append("")
            out.append(
                f"ASSG's adaptation bounds come from the 3 dB gain-margin rule at its tuned nominal gains: "
                f"GM0 = {gm:.2f} dB"
                + ("." if gm > 3.0 else " (the linearised loop without the predictor has less than 3 dB or is "
                   "unstable, so the rule leaves no room above the nominal gains: upper bounds = nominal).")
            )
        out.append("")

    out.append("## Summary")
    out.append("")
    beats = []
    for t in trajectories:
        for b in BUILDS:
            a = get(t, "assg", b, "rmse_m")
            vs = [get(t, c, b, "rmse_m") for c in ("pid", "fpid", "smcpid")]
            if a is not None and all(v is not None for v in vs):
                beats.append((t, b, all(a < v for v in vs)))
    for t, b, ok in beats:
        out.append(
            f"- {t}, {b} build: ASSG {'has the smallest RMSE of the four' if ok else 'does not have the smallest RMSE'}."
        )
    if statements:
        out.extend(statements)
    else:
        out.append("- ASSG beats every baseline in every run, and no run saturated or reported a step error.")
    out.append("")
    return "\n".join(out)


def render_baselines(get, trajectories: Sequence[str], statements: list[str]) -> list[str]:
    """The second Table 4: issue 20's baselines, with the same metrics as the paper's four (no
    paper columns: the paper has none of them), their RMSE ratios and issue 20's goal."""
    if not any(get(t, c, b, "rmse_m") is not None for t in trajectories for c in NEW_CONTROLLERS for b in BUILDS):
        return []
    out = ["## Table 4b: the baselines an engineer would flash today (issue 20)", ""]
    out.append(
        "PID with velocity and acceleration feedforward (PID_FF), ASSG with the same feedforward (ASSG_FF), linear "
        "ADRC and a PID with a filtered Smith predictor (SMITHPID), on the same runs, plant and metrics as above; "
        "the paper has none of them. Their parameter files are listed at the top; the feedforward gets r′, r″ "
        "from the trajectory's formula."
    )
    out.append("")
    for t in trajectories:
        out.append(f"### {t}")
        out.append("")
        out.append("| controller | RMSE float [mm] | RMSE fixed [mm] | fixed / float | ARE float [%] | ARE fixed [%] "
                   "| max abs err float [mm] | energy float [J] | rms du float [rpm] | u hf float [rpm] "
                   "| sat float / fixed | errors float / fixed |")
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for c in NEW_CONTROLLERS:
            sat = f"{_num(get(t, c, 'float', 'saturations'), 'd')} / {_num(get(t, c, 'fixed', 'saturations'), 'd')}"
            err = f"{_num(get(t, c, 'float', 'step_errors'), 'd')} / {_num(get(t, c, 'fixed', 'step_errors'), 'd')}"
            out.append(
                f"| {LABEL[c]} | {_mm(get(t, c, 'float', 'rmse_m'))} | {_mm(get(t, c, 'fixed', 'rmse_m'))} "
                f"| {_num(_ratio(get(t, c, 'fixed', 'rmse_m'), get(t, c, 'float', 'rmse_m')), '.4f')} "
                f"| {_num(get(t, c, 'float', 'are_pct'), '.4f')} | {_num(get(t, c, 'fixed', 'are_pct'), '.4f')} "
                f"| {_mm(get(t, c, 'float', 'max_abs_err_m'))} | {_num(get(t, c, 'float', 'energy_j'), '.1f')} "
                f"| {_num(get(t, c, 'float', 'du_rms_rpm'), '.2f')} | {_num(get(t, c, 'float', 'u_hf_rms_rpm'), '.2f')} "
                f"| {sat} | {err} |"
            )
        out.append("")
        out.append("RMSE ratios:")
        out.append("")
        out.append("| ratio | float | fixed | what it says |")
        out.append("|---|---:|---:|---|")
        for a, b, why in BASELINE_RATIOS:
            rf = _ratio(get(t, a, "float", "rmse_m"), get(t, b, "float", "rmse_m"))
            rx = _ratio(get(t, a, "fixed", "rmse_m"), get(t, b, "fixed", "rmse_m"))
            out.append(f"| {LABEL[a]} / {LABEL[b]} | {_num(rf, '.3f')} | {_num(rx, '.3f')} | {why} |")
        out.append("")
        for b in BUILDS:
            r = _ratio(get(t, "pid_ff", b, "rmse_m"), get(t, "pid", b, "rmse_m"))
            if r is not None:
                statements.append(
                    f"- Issue 20's goal on the {t} ({b} build): PID_FF / PID = {r:.3f}: "
                    f"**{'met' if r <= GOAL_PID_FF else 'not met'}** (<= {GOAL_PID_FF:g})."
                )
            r = _ratio(get(t, "assg_ff", b, "rmse_m"), get(t, "pid_ff", b, "rmse_m"))
            if r is not None and not r < 1.0:
                statements.append(
                    f"- **ASSG's mechanisms add nothing on top of the feedforward** on the {t} ({b} build): "
                    f"ASSG_FF / PID_FF = {r:.3f}."
                )
    return out


# ------------------------------------------------------------------------ running
def params_header(path: Path) -> str:
    """Who wrote a parameter file: its description line and whether the tuner wrote it."""
    desc, tuned = "", False
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                s = line.strip()
                if s.startswith("; tune:"):
                    tuned = True
                elif s.startswith((";", "#")):
                    if not desc:
                        desc = s.lstrip(";#").strip()
                elif s:
                    break
    except OSError:
        return "(cannot read it)"
    return f"{desc} ({'written by the tuner' if tuned else 'not written by the tuner'})"


def run_all(
    binary: str | Path,
    out: Path,
    *,
    root: Path,
    params_dir: Path,
    workers: int | None = None,
    trajectories: Sequence[str] = tuple(EVAL_SCENARIOS),
    controllers: Sequence[str] = CONTROLLERS,
    builds: Sequence[str] = BUILDS,
    log=print,
) -> list[dict]:
    csv_dir = out / "csv"
    csv_dir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for t in trajectories:
        for c in controllers:
            for b in builds:
                jobs.append(
                    SilJob(
                        scenario=root / EVAL_SCENARIOS[t],
                        controller=c,
                        fixed=(b == "fixed"),
                        params=params_dir / f"ctl_{c}.ini",
                        csv=csv_dir / csv_name(t, c, b),
                        tag=(t, c, b),
                    )
                )
    n = len(jobs)
    done = [0]

    def on_done(i, job, res, err):
        done[0] += 1
        t, c, b = job.tag
        if err is None:
            log(f"[{done[0]:2d}/{n}] {t} {c} {b}: RMSE {res['rmse_m'] * 1e3:.3f} mm ({res['wall_s']:.1f} s)")
        else:
            log(f"[{done[0]:2d}/{n}] {t} {c} {b}: FAILED")

    results = silrun.run_many(binary, jobs, workers=workers, root=root, on_done=on_done)
    rows = []
    for job, res in zip(jobs, results):
        t, c, b = job.tag
        if res.get("build") != b:
            raise silrun.SilError(f"asked for the {b} build, the runner reports '{res.get('build')}'")
        row = dict(res)
        row.update(trajectory=t, controller=c, build=b)
        row["du_rms_rpm"] = command_roughness(job.csv)
        rows.append(row)
    return rows


def command_roughness(csv_path) -> float | None:
    """RMS of the command's change per control step [rpm] (how much the command chatters)."""
    import numpy as np

    try:
        with open(csv_path, encoding="utf-8") as f:
            head = f.readline().strip().split(",")
        u = np.loadtxt(csv_path, delimiter=",", skiprows=1, usecols=head.index("u_rpm"), ndmin=1)
    except (OSError, ValueError):
        return None
    return float(np.sqrt(np.mean(np.diff(u) ** 2))) if len(u) > 1 else None


def _written_on(params_file: Path) -> str | None:
    """The date of the tuner's "written by the tuner ... on DATE" header line of a parameter file."""
    try:
        text = params_file.read_text(encoding="utf-8")
    except OSError:
        return None
    m = re.search(r"^; tune: written by the tuner .* on (\d{4}-\d\d-\d\d \d\d:\d\d UTC)\s*$", text, re.M)
    return m.group(1) if m else None


def read_tuning(path: Path, params_dir: Path) -> dict[str, dict] | None:
    """The controllers of a tuning.json, each checked against its file in ``params_dir``: an
    entry whose written or tuned values are not the file's says so (``not_this_file``) instead
    of describing another tuning.  None if there is no readable record."""
    if not path.is_file():
        return None
    try:
        ctl = json.loads(path.read_text(encoding="utf-8")).get("controllers")
    except (ValueError, AttributeError):
        return None
    if not isinstance(ctl, dict):
        return None
    out: dict[str, dict] = {}
    for c, t in ctl.items():
        pf = params_dir / f"ctl_{c}.ini"
        try:
            have = tune.read_ini_flat(pf)
        except (OSError, ValueError) as exc:
            out[c] = {"not_this_file": f"cannot read {pf.name}: {exc}"}
            continue
        when = _written_on(pf)
        if when and t.get("written_at") and when != t["written_at"]:
            out[c] = {"not_this_file": f"{pf.name} was written on {when}, this record on {t['written_at']}"}
            continue
        want = dict(t.get("written") or {})
        want.update({k: v for k, v in (t.get("tuned") or {}).items() if k != tune.DELTA_RATIO})
        diff = sorted(k for k, v in want.items() if k not in have or have[k] != float(v))
        out[c] = dict(t) if not diff else {
            "not_this_file": f"{pf.name} has other values ({', '.join(diff[:3])}{', ...' if len(diff) > 3 else ''})"}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-sil-report", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/host/assg_sil", help="the float runner (the fixed one sits next to it)")
    ap.add_argument("--out", default="results", help="output directory")
    ap.add_argument("--root", default=None, help="repository root (default: the one of this package)")
    ap.add_argument("--params-dir", default="params", help="directory of ctl_<controller>.ini")
    ap.add_argument("--tuning", default="results/tuning.json",
                    help="the tuner's record (tuning.json) of the parameter files; a controller whose file it "
                         "does not describe is shown as such (default: where `make tune` writes it)")
    ap.add_argument("--workers", type=int, default=None, help="runner processes at once (default 2)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    args = ap.parse_args(argv)

    root = Path(args.root).resolve() if args.root else silrun.repo_root()
    binary = Path(args.bin)
    binary = binary if binary.is_absolute() else (Path.cwd() / binary).resolve()
    out = Path(args.out)
    out = out if out.is_absolute() else (Path.cwd() / out)
    params_dir = Path(args.params_dir)
    params_dir = params_dir if params_dir.is_absolute() else root / params_dir
    t0 = time.perf_counter()
    try:
        rows = run_all(binary, out, root=root, params_dir=params_dir, workers=args.workers)
    except silrun.SilError as exc:
        print(f"assg-sil-report: {exc}", file=sys.stderr)
        return 1
    t_runs = time.perf_counter() - t0
    write_table_csv(rows, out / "table4.csv")
    header = [
        f"Runs: {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}, runner `{_rel(binary, root)}` "
        f"(and `-fixed`), scenarios {', '.join(f'`{v}`' for v in EVAL_SCENARIOS.values())}, "
        f"plant `params/eha_default.ini`."
    ]
    # provenance (issue 19, item 7): this run and the hash of its inputs (tools/assg_tools/results_check.py)
    from . import provenance, results_check
    header.append(f"Provenance: {provenance.stamp(provenance.new_run_id(), results_check.table4_inputs_hash(root, params_dir))}"
                  f" (the parameter files, scenarios and plant); code sha256 {results_check.code_hash(root, binary)}.")
    header.append("Parameter files:")
    header.append("")
    for c in CONTROLLERS:
        header.append(f"- `{_rel(params_dir / f'ctl_{c}.ini', root)}`: {params_header(params_dir / f'ctl_{c}.ini')}")
    tj = Path(args.tuning)
    tj = tj if tj.is_absolute() else root / tj
    tuning = read_tuning(tj, params_dir)
    (out / "table4.md").write_text(
        render_markdown(rows, header_lines=header, tuning=tuning, tuning_source=_rel(tj, root)), encoding="utf-8"
    )
    print(f"wrote {out / 'table4.csv'}, {out / 'table4.md'} ({t_runs:.1f} s of runs)")
    if not args.no_plots:
        from . import plots

        t1 = time.perf_counter()
        files = plots.plot_all(out, trajectories=tuple(EVAL_SCENARIOS), params_dir=params_dir, workers=args.workers)
        print(f"wrote {len(files)} figures in {out} ({time.perf_counter() - t1:.1f} s)")
    print(f"sil report: done in {time.perf_counter() - t0:.1f} s")
    return 0


def _rel(p: Path, root: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(root))
    except ValueError:
        return str(p)


if __name__ == "__main__":
    sys.exit(main())
