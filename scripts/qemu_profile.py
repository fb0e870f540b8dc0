#!/usr/bin/env python3
"""Instruction profile of a Cortex-M image in QEMU, per function.

QEMU runs the image one instruction per translation block (-singlestep) and
logs every block it executes (-d exec,nochain) whose address lies in the
image's text (-dfilter); the log goes through a pipe, and each line adds one
to its program counter.  The counts are executed instructions, exact and
repeatable like the -icount figures of `make test-target` (QEMU does not
emulate the cycle counter).  Each function's count is the instructions inside
its own body (callees not included); "calls" is how often its first
instruction ran, so count / calls is the cost per call when the function is
entered once per call (a loop back to the first instruction inflates calls).

  scripts/qemu_profile.py build/arm/pil/bench-m4-fixed.elf [--top 30] [--annotate FN] [--out FILE]

The bench image runs every controller and the parts of ASSG (pil_bench.c),
so the totals mix them; the per-call figures are what to quote.
"""
import argparse
import collections
import os
import subprocess
import sys
import tempfile
import threading

QEMU = [os.environ.get("QEMU", "qemu-system-arm"), "-M", "mps2-an386", "-nographic", "-monitor", "none",
        "-semihosting-config", "enable=on,target=native", "-icount", "shift=0"]
CROSS = os.environ.get("CROSS", "arm-none-eabi-")


def symbols(elf):
    """(start, size, name) of the code symbols, Thumb bit cleared."""
    out = subprocess.run([CROSS + "nm", "-S", "--defined-only", elf], capture_output=True, text=True,
                         check=True).stdout
    syms = []
    for line in out.splitlines():
        f = line.split()
        if len(f) == 4 and f[2] in "tTW" and int(f[1], 16) > 0:
            syms.append((int(f[0], 16) & ~1, int(f[1], 16), f[3]))
    return sorted(syms)


def text_range(syms):
    return min(a for a, _, _ in syms), max(a + s for a, s, _ in syms)


def run(elf, lo, hi, timeout):
    """Run QEMU, return {pc: count}."""
    counts = collections.Counter()
    with tempfile.TemporaryDirectory() as d:
        fifo = os.path.join(d, "trace")
        os.mkfifo(fifo)

        def read_trace():
            with open(fifo, "r", encoding="ascii", errors="replace") as f:
                for line in f:
                    # "Trace 0: 0x7f.. [00800408/000061d0/00000010/ff020201] symbol"
                    if line.startswith("Trace"):
                        i = line.find("[")
                        if i >= 0:
                            counts[int(line[i + 10:i + 18], 16)] += 1

        reader = threading.Thread(target=read_trace, daemon=True)
        reader.start()
        cmd = QEMU + ["-singlestep", "-d", "exec,nochain", "-dfilter", f"{lo:#x}..{hi - 1:#x}", "-D", fifo,
                      "-kernel", elf]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            sys.exit(f"qemu_profile: QEMU did not finish within {timeout:.0f} s")
        # if QEMU never opened its log, the reader still waits in open(): give it a writer that closes at once
        try:
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass
        reader.join(timeout=60)
        if proc.returncode != 0:
            sys.exit(f"qemu_profile: QEMU exited with {proc.returncode}:\n{proc.stdout}{proc.stderr}")
        if not counts:
            sys.exit("qemu_profile: the trace was empty")
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf")
    ap.add_argument("--top", type=int, default=30, help="functions to list (default 30)")
    ap.add_argument("--annotate", action="append", default=[], metavar="FN",
                    help="also print FN's disassembly with executions per call")
    ap.add_argument("--out", help="write the report (markdown) to this file too")
    ap.add_argument("--calls-to", action="append", default=[], metavar="FN",
                    help="also list the call sites of FN (bl FN) with how often each ran")
    ap.add_argument("--timeout", type=float, default=900.0)
    a = ap.parse_args()
    if not os.path.isfile(a.elf):
        sys.exit(f"qemu_profile: no such image: {a.elf}")
    syms = symbols(a.elf)
    lo, hi = text_range(syms)
    print(f"qemu_profile: tracing {a.elf} ({lo:#x}..{hi:#x}); this takes about a minute", file=sys.stderr)
    counts = run(a.elf, lo, hi, a.timeout)
    total = sum(counts.values())
    rows = []
    names = collections.Counter(n for _, _, n in syms)
    for start, size, name in syms:
        if names[name] > 1:                                   # static copies, one per translation unit
            name = f"{name}@{start:#x}"
        c = sum(v for pc, v in counts.items() if start <= pc < start + size)
        if c:
            calls = counts.get(start, 0)
            rows.append((c, name, calls))
    rows.sort(reverse=True)
    md = [f"# Instruction profile of `{a.elf}`", "",
          "`scripts/qemu_profile.py`: QEMU -singlestep -d exec,nochain, one count per executed instruction; "
          "each function's own body (callees not included).", "",
          f"{total} instructions traced.", "",
          "| function | instructions | share | calls | per call |", "|---|---:|---:|---:|---:|"]
    for c, name, calls in rows[:a.top]:
        per = f"{c / calls:.1f}" if calls else "-"
        md.append(f"| `{name}` | {c} | {100.0 * c / total:.1f} % | {calls} | {per} |")
    for fn in a.annotate:
        ent = [s for s in syms if s[2] == fn]
        if not ent:
            sys.exit(f"qemu_profile: no function {fn}")
        start, size, _ = ent[0]
        calls = max(counts.get(start, 0), 1)
        dis = subprocess.run([CROSS + "objdump", "-d", "--no-show-raw-insn", f"--start-address={start:#x}",
                              f"--stop-address={start + size:#x}", a.elf], capture_output=True, text=True,
                             check=True).stdout
        md += ["", f"## `{fn}`: executions per call", "", "```"]
        for line in dis.splitlines():
            head = line.split(":", 1)[0].strip()
            try:
                pc = int(head, 16)
            except ValueError:
                continue
            md.append(f"{counts.get(pc, 0) / calls:7.2f} {line.strip()}")
        md.append("```")
    if a.calls_to:
        dis = subprocess.run([CROSS + "objdump", "-d", "--no-show-raw-insn", a.elf], capture_output=True,
                             text=True, check=True).stdout
        for fn in a.calls_to:
            md += ["", f"## Call sites of `{fn}`", "", "| caller | site | executions |", "|---|---|---:|"]
            caller = "?"
            for line in dis.splitlines():
                if line.endswith(">:"):
                    caller = line.split("<", 1)[1].rstrip(">:")
                elif f"<{fn}>" in line and "\tbl" in line:
                    pc = int(line.split(":", 1)[0], 16)
                    md.append(f"| `{caller}` | {pc:#x} | {counts.get(pc, 0)} |")
    text = "\n".join(md) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
