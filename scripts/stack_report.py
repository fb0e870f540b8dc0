#!/usr/bin/env python3
"""Worst-path stack report and size budgets of the firmware images.

Stack mode (one image):

    stack_report.py --elf IMAGE.elf --ci A.ci B.ci ... [--objdump arm-none-eabi-objdump]
                    [--indirect f,g,...] [--isr SysTick_Handler,...] [--exception-frame 104]
                    [--entry Reset_Handler] [--check-stack] [--nm arm-none-eabi-nm]

  * The frame of every compiled function comes from gcc's -fstack-usage, as
    written into the call graph of -fcallgraph-info=su (one .ci file per object,
    VCG format: nodes carry "N bytes (static)", edges are the direct calls;
    indirect calls go to the node "__indirect_call").
  * Functions without a .ci node (libgcc, newlib: memcpy, __aeabi_ldivmod ...)
    are read from the image's disassembly: the frame is the prologue's push /
    vpush / sub sp, the callees are its bl/b.w targets.
  * Indirect calls are the calls through the HAL table: each one is taken as
    a call to the deepest function of --indirect.
  * The worst case is the deepest path from the entry (Reset_Handler -> main)
    plus, for every interrupt handler, its own deepest path and the exception
    frame the core pushes (104 bytes with the FPU context, 32 without):
    every handler is assumed to preempt at the worst moment, nested.
  * Recursion and dynamic frames are reported as errors: the bound would not hold.
  --check-stack fails if the worst case exceeds the image's stack
  (__stack_top__ - __stack_limit__ of the linker script).

Budget mode (several images):

    stack_report.py --budget A.elf B.elf ... --size arm-none-eabi-size --nm arm-none-eabi-nm

  prints flash (.text, .ARM.*, .data load image) and RAM (.stack + .data + .bss
  + .noinit) of each image against the product budgets (64 KiB, 8 KiB), and
  checks that no image links the heap (malloc, free, _sbrk) and which
  floating-point support routines each one links.
  Standard library only.
"""
import argparse
import re
import subprocess
import sys
from collections import defaultdict

FLASH_BUDGET = 64 * 1024
RAM_BUDGET = 8 * 1024


# ---------------------------------------------------------------------------
# call graph from the .ci files
# ---------------------------------------------------------------------------
NODE_RE = re.compile(r'node:\s*\{\s*title:\s*"([^"]*)"\s*label:\s*"([^"]*)"')
EDGE_RE = re.compile(r'edge:\s*\{\s*sourcename:\s*"([^"]*)"\s*targetname:\s*"([^"]*)"')
BYTES_RE = re.compile(r"(\d+) bytes \(([a-z,]+)\)")


def plain(name):
    """'path/file.c:func' -> 'func'."""
    return name.rsplit(":", 1)[-1]


def read_ci(paths):
    frames = {}      # title -> (bytes, kind, where)
    edges = defaultdict(set)
    for p in paths:
        with open(p, encoding="utf-8", errors="replace") as f:
            text = f.read()
        for title, label in NODE_RE.findall(text):
            m = BYTES_RE.search(label)
            if m:
                parts = label.split("\\n")
                where = parts[1] if len(parts) > 1 else ""
                frames[title] = (int(m.group(1)), m.group(2), where)
        for src, dst in EDGE_RE.findall(text):
            edges[src].add(dst)
    return frames, edges


# ---------------------------------------------------------------------------
# disassembly of the image, for functions gcc did not describe
# ---------------------------------------------------------------------------
FUNC_RE = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
INSN_RE = re.compile(r"^\s+[0-9a-f]+:\s+(\S+)\s*(.*)$")


def reglist_words(ops):
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 0
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            n += int(b.strip()[1:]) - int(a.strip()[1:]) + 1
        elif part:
            n += 1
    return n


def read_objdump(objdump, elf):
    out = subprocess.run([objdump, "-d", "--no-show-raw-insn", elf], check=True,
                         capture_output=True, text=True).stdout
    funcs = {}
    cur = None
    for line in out.splitlines():
        m = FUNC_RE.match(line)
        if m:
            cur = m.group(2)
            funcs[cur] = {"frame": 0, "callees": set(), "n": 0, "prologue": True}
            continue
        if cur is None:
            continue
        m = INSN_RE.match(line)
        if not m:
            continue
        op, ops = m.group(1), m.group(2)
        fn = funcs[cur]
        fn["n"] += 1
        if fn["prologue"] and fn["n"] <= 8:
            if op in ("push", "push.w", "stmdb", "stmdb.w") and ("sp!" in ops or op.startswith("push")):
                fn["frame"] += 4 * reglist_words(ops)
            elif op in ("vpush", "vpush.64", "vstmdb"):
                words = reglist_words(ops)
                fn["frame"] += (8 if "d" in ops.split("{", 1)[-1][:2] else 4) * words
            elif op.startswith("sub") and re.match(r"sp,\s*(sp,\s*)?#", ops):
                fn["frame"] += int(re.search(r"#(\d+)", ops).group(1))
        if op in ("bl", "blx", "b.w", "b") and "<" in ops:
            tgt = re.search(r"<([^>+]+)(\+0x[0-9a-f]+)?>", ops)
            if tgt and not tgt.group(2) and tgt.group(1) != cur:
                fn["callees"].add(tgt.group(1))  # bl: a call; b/b.w to a function start: a tail call
    # only function names are callees (branches inside a function carry an offset)
    names = set(funcs)
    for fn in funcs.values():
        fn["callees"] &= names
    return funcs


# ---------------------------------------------------------------------------
def stack_mode(a):
    frames, edges = read_ci(a.ci)
    dis = read_objdump(a.objdump, a.elf) if a.elf else {}
    linked = set(dis)
    by_plain = defaultdict(list)
    for t in frames:
        by_plain[plain(t)].append(t)
    indirect = [x for x in a.indirect.split(",") if x] if a.indirect else []
    errors, notes, estimated = [], [], set()

    def resolve(name):
        """A call target as a node title (a .ci title, or the plain name of a disassembled function)."""
        if name in frames:
            return name
        cands = by_plain.get(plain(name), [])
        if len(cands) == 1:
            return cands[0]
        return plain(name)

    memo, onstack = {}, set()

    def worst(node):
        if node in memo:
            return memo[node]
        if node in onstack:
            errors.append(f"recursion through {plain(node)}: no static bound")
            return (0, [])
        onstack.add(node)
        if node in frames:
            own, kind, _ = frames[node]
            if kind != "static":
                errors.append(f"{plain(node)} has a {kind} frame: no static bound")
            callees = set()
            for e in edges.get(node, ()):
                if e == "__indirect_call":
                    if not indirect:
                        notes.append(f"{plain(node)} makes an indirect call and no --indirect targets were given")
                    callees.update(indirect)
                else:
                    callees.add(e)
            # calls the compiler emitted itself (libgcc helpers) are only in the disassembly
            if plain(node) in dis:
                callees.update(dis[plain(node)]["callees"])
        elif node in dis:
            own = dis[node]["frame"]
            estimated.add(node)
            callees = set(dis[node]["callees"])
        else:
            own, callees = 0, set()
            if node not in ("__indirect_call",):
                notes.append(f"{node}: no frame information (assumed 0)")
        best = (0, [])
        for c in sorted(callees):
            r = resolve(c)
            if r == node:
                continue
            if linked and plain(r) not in linked:
                continue  # not in this image (removed by --gc-sections)
            w = worst(r)
            if w[0] > best[0]:
                best = w
        onstack.discard(node)
        memo[node] = (own + best[0], [(node, own)] + best[1])
        return memo[node]

    entry = resolve(a.entry)
    main_total, main_path = worst(entry)
    lines = [f"Stack report: {a.elf}", f"  frames: -fstack-usage via -fcallgraph-info=su ({len(a.ci)} objects); "
             f"functions without them: prologue of the disassembly"]
    lines.append(f"  worst path from {a.entry}: {main_total} B")
    for n, b in main_path:
        lines.append(f"    {b:6d}  {plain(n)}{'  (estimated from the disassembly)' if n in estimated else ''}")
    for extra in [x for x in a.extra.split(",") if x]:
        r = resolve(extra)
        if linked and plain(r) not in linked:
            continue
        t, path = worst(r)
        lines.append(f"  worst path from {extra}: {t} B  ({' > '.join(plain(n) for n, _ in path)})")
    isr_total = 0
    for isr in [x for x in a.isr.split(",") if x]:
        r = resolve(isr)
        if linked and plain(r) not in linked:
            continue
        t, path = worst(r)
        isr_total += t + a.exception_frame
        lines.append(f"  interrupt {isr}: {t} B + exception frame {a.exception_frame} B = {t + a.exception_frame} B"
                     f"  ({' > '.join(plain(n) for n, _ in path)})")
    total = main_total + isr_total
    stack_size = None
    if a.nm and a.elf:
        syms = {}
        for line in subprocess.run([a.nm, a.elf], check=True, capture_output=True, text=True).stdout.splitlines():
            p = line.split()
            if len(p) == 3:
                syms[p[2]] = int(p[0], 16)
        if "__stack_top__" in syms and "__stack_limit__" in syms:
            stack_size = syms["__stack_top__"] - syms["__stack_limit__"]
    verdict = ""
    if stack_size is not None:
        verdict = f" of {stack_size} B stack (margin {stack_size - total} B)"
    lines.append(f"WORST {a.elf}: main path {main_total} B + interrupts {isr_total} B = {total} B{verdict}")
    top = sorted(((v[0], plain(k), v[2]) for k, v in frames.items() if not linked or plain(k) in linked),
                 reverse=True)[:12]
    lines.append("  largest frames:")
    for b, n, where in top:
        lines.append(f"    {b:6d}  {n}  {where}")
    for e in sorted(set(errors)):
        lines.append(f"  ERROR: {e}")
    for n in sorted(set(notes)):
        lines.append(f"  note: {n}")
    print("\n".join(lines))
    if errors:
        return 1
    if a.check_stack and stack_size is not None and total > stack_size:
        print(f"*** {a.elf}: the worst-case stack {total} B exceeds the {stack_size} B stack", file=sys.stderr)
        return 1
    return 0


# ---------------------------------------------------------------------------
def budget_mode(a):
    rc = 0
    print(f"  {'image':44s} {'flash':>8s} {'RAM':>8s}  (.stack+.data+.bss)   budget flash {FLASH_BUDGET}, RAM {RAM_BUDGET}"
          " (ELF:K gives an image its own flash budget of K KiB)")
    for spec in a.budget:
        elf, _, kib = spec.partition(":")
        flash_budget = int(kib) * 1024 if kib else FLASH_BUDGET
        out = subprocess.run([a.size, "-A", elf], check=True, capture_output=True, text=True).stdout
        sec = {}
        for line in out.splitlines():
            p = line.split()
            if len(p) >= 3 and p[0].startswith(".") and p[1].isdigit():
                sec[p[0]] = int(p[1])
        flash = sum(sec.get(s, 0) for s in (".text", ".ARM.exidx", ".ARM.extab", ".data"))
        ram = sum(sec.get(s, 0) for s in (".stack", ".data", ".bss", ".noinit"))
        ok = flash <= flash_budget and ram <= RAM_BUDGET
        own = f" (flash budget {flash_budget})" if kib else ""
        print(f"  {elf:44s} {flash:8d} {ram:8d}  ({sec.get('.stack', 0)}+{sec.get('.data', 0)}+"
              f"{sec.get('.bss', 0) + sec.get('.noinit', 0)})  {'within budget' if ok else 'OVER BUDGET'}{own}")
        syms = subprocess.run([a.nm, elf], check=True, capture_output=True, text=True).stdout.split()
        heap = sorted(set(s for s in syms if s in ("malloc", "free", "calloc", "realloc", "_sbrk", "_malloc_r")))
        fp = sorted(set(s for s in syms if re.fullmatch(r"__aeabi_[fd](add|sub|mul|div|cmp\w*|2\w+)|__aeabi_[iul]+2[fd]", s)))
        print(f"  {'':44s} heap: {'NONE' if not heap else 'USES ' + ' '.join(heap)}; "
              f"software floating point: {'none' if not fp else ' '.join(fp)}")
        if heap or not ok:
            rc = 1
    return rc


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elf")
    ap.add_argument("--ci", nargs="*", default=[])
    ap.add_argument("--objdump", default="arm-none-eabi-objdump")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--indirect", default="")
    ap.add_argument("--isr", default="")
    ap.add_argument("--entry", default="Reset_Handler")
    ap.add_argument("--extra", default="", help="more functions whose worst path to print (e.g. the tick)")
    ap.add_argument("--exception-frame", type=int, default=32)
    ap.add_argument("--check-stack", action="store_true")
    ap.add_argument("--budget", nargs="*")
    a = ap.parse_args()
    if a.budget:
        return budget_mode(a)
    if not a.elf:
        ap.error("--elf is required")
    return stack_mode(a)


if __name__ == "__main__":
    sys.exit(main())
