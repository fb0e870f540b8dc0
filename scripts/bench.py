#!/usr/bin/env python3
"""Instruction counts per controller step, counted by callgrind.

Callgrind collects only inside the controller's step function
(--toggle-collect, inclusive of everything it calls), over N steps of a
closed-loop-like signal; the count divided by N is the cost of one step.
The test harness (signal generation, plant) is not counted.  Counts are
repeatable for the same binary and inputs.  Writes bench.json and bench.md.

With --sil, also the whole SIL run (build/host/assg_sil and assg_sil-fixed on
scenarios/sine.ini, 20 s simulated): instructions per simulated second of the
whole process, the share inside eha_plant_step (--toggle-collect) per control
step and per nominal plant sub-step, and the fixed cost of a run (process
start, dynamic linking, reading the parameter and scenario files, init),
extrapolated to 0 s from 0.01 s and 0.02 s runs of the same scenario.

Wall-clock figures (the SIL real-time factor, best of 5, and the CAN load test's
latencies from make test-vcan) depend on the machine and its load: they go to
--wallclock-out (build/bench/wallclock.md and .json), which is not committed.
"""
import argparse
import configparser
import json
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONTROLLERS = ["pid", "fpid", "smcpid", "aspid", "assg"]
STEP_FN = {"pid": "assg_pid_step", "fpid": "assg_fpid_step", "smcpid": "assg_smcpid_step",
           "aspid": "assg_aspid_step", "assg": "assg_ctrl_step"}
N = 4000


def instructions(binary: str, ctl: str, steps: int) -> tuple[int, dict]:
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         f"--toggle-collect={STEP_FN[ctl]}", binary, ctl, str(steps)],
        capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.exit(f"bench: {binary} {ctl} failed:\n{proc.stderr}")
    m = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    if not m:
        sys.exit(f"bench: no callgrind total in:\n{proc.stderr}")
    return int(m.group(1)), json.loads(proc.stdout.strip().splitlines()[-1])


def callgrind_total(cmd: list[str], toggle: str | None = None) -> int:
    """Instructions of one run of cmd under callgrind (only inside toggle if given)."""
    vg = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"]
    if toggle:
        vg.append(f"--toggle-collect={toggle}")
    proc = subprocess.run(vg + cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.exit(f"bench: {' '.join(cmd)} failed under callgrind:\n{proc.stderr}")
    m = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    if not m:
        sys.exit(f"bench: no callgrind total in:\n{proc.stderr}")
    return int(m.group(1))


def nominal_substeps_per_control_step(scenario: Path) -> int:
    """ceil(control period / solver.substep_max_s), as eha_plant_step() splits a call."""
    sc = configparser.ConfigParser(inline_comment_prefixes=(";", "#"))
    sc.read(scenario)
    pl = configparser.ConfigParser(inline_comment_prefixes=(";", "#"))
    pl.read(Path("params") / "eha_default.ini")
    dt = float(sc["scenario"]["control_period_us"]) * 1e-6
    return max(1, math.ceil(dt / float(pl["solver"]["substep_max_s"]) * (1.0 - 1e-12)))


def sil_instructions(sil: str) -> dict:
    """Callgrind counts of whole SIL runs: PID and ASSG, float and fixed."""
    scen = Path("scenarios/sine.ini")
    text = scen.read_text()
    nsub = nominal_substeps_per_control_step(scen)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        # the fixed cost of a run: 0.01 s and 0.02 s runs extrapolated to 0 s
        short = []
        for d in ("0.01", "0.02"):
            short.append(Path(tmp) / f"sine_{d}.ini")
            short[-1].write_text(re.sub(r"(?m)^duration_s\s*=.*$", f"duration_s = {d}", text))
        for ctl in ("pid", "assg"):
            for build in ("float", "fixed"):
                base = [sil, "--controller", ctl] + (["--fixed"] if build == "fixed" else [])
                # --fixed execs assg_sil-fixed: count that binary directly
                if build == "fixed":
                    base = [sil + "-fixed", "--controller", ctl]
                run = base + ["--scenario", str(scen)]
                info = json.loads(subprocess.run(run, capture_output=True, text=True, check=True).stdout)
                steps, sim = info["steps"], info["duration_s"]
                total = callgrind_total(run)
                plant = callgrind_total(run, "eha_plant_step")
                c1, c2 = (callgrind_total(base + ["--scenario", str(f)]) for f in short)
                m1, m2 = (callgrind_total(base + ["--scenario", str(f)], "main") for f in short)
                fixed_cost, fixed_main = 2 * c1 - c2, 2 * m1 - m2
                row = {"instructions_total": total,
                       "instructions_per_sim_s": round(total / sim),
                       "plant_share": round(plant / total, 3),
                       "plant_instructions_per_control_step": round(plant / steps, 1),
                       "plant_instructions_per_nominal_substep": round(plant / (steps * nsub), 1),
                       "nominal_substeps_per_control_step": nsub,
                       "fixed_cost_instructions": fixed_cost,
                       "fixed_cost_instructions_in_main": fixed_main}
                out[f"{ctl}_{build}"] = row
                print(f"bench: SIL {ctl} {build}: {total / sim / 1e6:.2f} M instr per simulated s, "
                      f"plant {100 * plant / total:.0f} % = {plant / (steps * nsub):.0f} per nominal sub-step; "
                      f"fixed cost of a run {fixed_cost / 1e6:.3f} M ({fixed_main / 1e6:.3f} M in main)")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--float", dest="flt", required=True)
    ap.add_argument("--fixed", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--sil", help="build/host/assg_sil: also count whole SIL runs and time them")
    ap.add_argument("--wallclock-out", default="build/bench",
                    help="folder for the wall-clock figures (not committed; default build/bench)")
    ap.add_argument("--vcan", default="build/vcan/bench_vcan.md",
                    help="make test-vcan's load-test figures, copied into the wall-clock report")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for build, binary in (("float", args.flt), ("fixed", args.fixed)):
        for ctl in CONTROLLERS:
            print(f"bench: {build:5s} {ctl:6s} ...", end="", flush=True)
            total, info = instructions(binary, ctl, N)
            per_step = total / N
            rows.append({"controller": ctl, "build": build, "instructions_per_step": round(per_step, 1),
                         "sizeof_bytes": info["sizeof"]})
            print(f" {per_step:8.1f} instr/step, {info['sizeof']} bytes")
    by = {(r["build"], r["controller"]): r for r in rows}
    ratios = {b: round(by[(b, "assg")]["instructions_per_step"] / by[(b, "pid")]["instructions_per_step"], 2)
              for b in ("float", "fixed")}
    rtf = {}
    sil_ir = sil_instructions(args.sil) if args.sil else {}
    if args.sil:
        for ctl in ("pid", "assg"):
            for build in ("float", "fixed"):
                cmd = [args.sil, "--scenario", "scenarios/sine.ini", "--controller", ctl]
                if build == "fixed":
                    cmd.append("--fixed")
                best = None
                for _ in range(5):
                    t0 = time.perf_counter()
                    stdout = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
                    wall = time.perf_counter() - t0
                    best = wall if best is None else min(best, wall)
                sim = json.loads(stdout)["duration_s"]
                rtf[f"{ctl}_{build}"] = round(sim / best, 1)
                print(f"bench: SIL {ctl} {build}: {sim:.0f} s simulated in {best * 1e3:.1f} ms wall "
                      f"(best of 5) = {sim / best:.0f}x real time")
    doc = {"method": f"valgrind --tool=callgrind --toggle-collect=<step function>, {N} steps, x86-64 gcc -O2",
           "rows": rows, "assg_over_pid": ratios,
           "sil_instructions": sil_ir,
           "goals": {"assg_over_pid_max": 20, "assg_sizeof_max": 512,
                     "sil_pid_float_instructions_per_sim_s_max": 2.0e6,
                     "sil_assg_float_instructions_per_sim_s_max": 4.0e6}}
    (out / "bench.json").write_text(json.dumps(doc, indent=2) + "\n")
    lines = ["# Benchmarks", "",
             "Instructions per controller step on x86-64 (gcc -O2), counted by `valgrind --tool=callgrind`",
             f"inside the step function only (`--toggle-collect`, callees included), over {N} steps, divided by {N}. "
             "Counts are repeatable; ratios between rows of one run are the figures to quote.", "",
             "| controller | build | instructions / step | sizeof(instance) [B] |",
             "|---|---|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['controller']} | {r['build']} | {r['instructions_per_step']:.1f} | {r['sizeof_bytes']} |")
    lines += ["", "| ratio | float | fixed | goal |", "|---|---:|---:|---:|",
              f"| ASSG step / PID step | {ratios['float']} | {ratios['fixed']} | <= 20 |",
              f"| sizeof(ASSG) [B] | {by[('float', 'assg')]['sizeof_bytes']} | "
              f"{by[('fixed', 'assg')]['sizeof_bytes']} | <= 512 |", ""]
    if sil_ir:
        lines += ["## SIL instructions per simulated second", "",
                  "One `assg_sil` run of `scenarios/sine.ini` (20 s simulated, 1 kHz control) under "
                  "`valgrind --tool=callgrind`: the whole process, and the part inside `eha_plant_step` "
                  "(`--toggle-collect`). A nominal sub-step is one of the `ceil(dt / substep_max_s)` sub-steps "
                  "of a control step (`solver.substep_max_s` of `params/eha_default.ini`); the plant halves one where "
                  "its local error or its valve regions ask for it, and that cost is included (docs/plant.md, "
                  "\"Integration\"). The fixed cost of a run (process start, dynamic linking, file reading, init; the "
                  "kernel's part of `exec` is not counted) is extrapolated to 0 s from 0.01 s and 0.02 s runs. "
                  "Repeatable. Goals (float): PID <= 2.0 M, ASSG <= 4.0 M.", "",
                  "| run | M instr / simulated s | plant share | plant instr / control step "
                  "| plant instr / nominal sub-step | fixed cost of a run [M instr] | of it in main |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for k, r in sil_ir.items():
            lines.append(f"| {k.replace('_', ' ')} | {r['instructions_per_sim_s'] / 1e6:.2f} | "
                         f"{100 * r['plant_share']:.0f} % | {r['plant_instructions_per_control_step']:.0f} | "
                         f"{r['plant_instructions_per_nominal_substep']:.0f} | "
                         f"{r['fixed_cost_instructions'] / 1e6:.3f} | "
                         f"{r['fixed_cost_instructions_in_main'] / 1e6:.3f} |")
        lines.append("")
    lines += ["Wall-clock figures (the SIL real-time factor, the CAN load test's latencies) depend on the machine "
              "and its load: `make bench` writes them to `build/bench/wallclock.md`, not here.", ""]
    # the target's figures stay in the file make test-target writes: a copy here went stale with every
    # make test-target run that came after make bench
    lines += ["## On the target (Cortex-M4 / M0+ in QEMU)", "",
              "Instructions per step and per control tick on the Cortex-M4F and M0+, image sizes and the worst "
              "stack path: `results/bench_target.md`, written by `make test-target`.", ""]
    (out / "bench.md").write_text("\n".join(lines))
    print(f"bench: wrote {out / 'bench.md'} and {out / 'bench.json'}")
    write_wallclock(Path(args.wallclock_out), rtf, Path(args.vcan))


def write_wallclock(wdir: Path, rtf: dict, vcan: Path) -> None:
    """The figures that change from run to run and machine to machine (not committed)."""
    wdir.mkdir(parents=True, exist_ok=True)
    lines = ["# Wall-clock figures of this machine", "",
             "Written by `make bench` at run time; they depend on the machine and its load, so they are not "
             "committed (the repeatable counts are in results/bench.md).", ""]
    if rtf:
        lines += ["## SIL real-time factor", "",
                  "Simulated seconds per wall second for one `assg_sil` run of `scenarios/sine.ini` (20 s, 1 kHz "
                  "control, plant sub-steps included, process start included), best of 5, one core. Goal: >= 500x.",
                  "", "| run | real-time factor |", "|---|---:|"]
        lines += [f"| {k.replace('_', ' ')} | {v:.0f}x |" for k, v in rtf.items()]
        lines.append("")
    if vcan.exists():
        lines += ["## CAN load and latency (SocketCAN, vcan0 in a VM)", "",
                  f"From `make test-vcan` ({vcan}, as it was when `make bench` ran):", ""]
        lines += [ln for ln in vcan.read_text().splitlines() if not ln.startswith("#")]
        lines.append("")
    else:
        lines += [f"No CAN load-test figures: {vcan} is written by `make test-vcan`.", ""]
    (wdir / "wallclock.md").write_text("\n".join(lines))
    (wdir / "wallclock.json").write_text(json.dumps({"sil_realtime_factor": rtf}, indent=2) + "\n")
    print(f"bench: wrote {wdir / 'wallclock.md'} (wall-clock, not committed)")


if __name__ == "__main__":
    main()
