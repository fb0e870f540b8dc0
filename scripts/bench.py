#!/usr/bin/env python3
"""Instruction counts per controller step, counted by callgrind.

Callgrind collects only inside the controller's step function
(--toggle-collect, inclusive of everything it calls), over N steps of a
closed-loop-like signal; the count divided by N is the cost of one step.
The test harness (signal generation, plant) is not counted.  Counts are
repeatable for the same binary and inputs.  Writes bench.json and bench.md.
"""
import argparse
import json
import re
import subprocess
import sys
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--float", dest="flt", required=True)
    ap.add_argument("--fixed", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--sil", help="build/host/assg_sil: also measure the SIL real-time factor")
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
           "rows": rows, "assg_over_pid": ratios, "sil_realtime_factor": rtf,
           "goals": {"assg_over_pid_max": 20, "assg_sizeof_max": 512}}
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
    if rtf:
        lines += ["## SIL real-time factor", "",
                  "Simulated seconds per wall second for one `assg_sil` run of `scenarios/sine.ini` (20 s, 1 kHz "
                  "control, plant sub-steps included, process start included), best of 5, one core. Goal: >= 500x.",
                  "", "| run | real-time factor |", "|---|---:|"]
        lines += [f"| {k.replace('_', ' ')} | {v:.0f}x |" for k, v in rtf.items()]
        lines.append("")
    target = out / "bench_target.md"
    if target.exists():
        lines += ["## On the target (Cortex-M4 / M0+ in QEMU)", "",
                  f"From `make test-target` ({target.name}, copied here as it was when `make bench` ran):", ""]
        body = target.read_text().splitlines()
        lines += [("#" + ln) if ln.startswith("#") else ln for ln in body]
        lines.append("")
    vcan = out / "bench_vcan.md"
    if vcan.exists():
        lines += ["## CAN load and latency (SocketCAN, vcan0 in a VM)", "",
                  f"From `make test-vcan` ({vcan.name}, copied here as it was when `make bench` ran):", ""]
        lines += [ln for ln in vcan.read_text().splitlines() if not ln.startswith("#")]
        lines.append("")
    (out / "bench.md").write_text("\n".join(lines))
    print(f"bench: wrote {out / 'bench.md'} and {out / 'bench.json'}")


if __name__ == "__main__":
    main()
