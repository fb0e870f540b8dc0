#!/usr/bin/env python3
"""Checks of the STM32F405 QEMU runs (make test-stm32).

    st_check.py --logs build/stm32f405/test --host build/arm/pil --ctls "assg pid"

* boot.log (the boot image, 2000 tasks at 1 kHz): the clock line reports the
  HSI fallback with its reason (QEMU does not emulate the RCC, so HSE and the
  PLL never report ready), the loop reached RUN, no fault, no overrun, every
  task reloaded the watchdog.
* fault-stack.log, fault-crash.log (the fault image, product fault path): the first
  start overflows the stack into the MPU guard (or runs an undefined instruction),
  the handler records it and resets, and the restart reports reset cause 5
  (ECU_RESET_STACK) after a MemManage (exception 4) with the SP inside the guard
  (0x20000000..0x200001FF), or 4 (ECU_RESET_FAULT) after a UsageFault (6) with
  the faulting PC: one QEMU process, no lock-up, no second first start.
* closed-<build>-<ctl>.log against the host's virtual ECU of the same build
  (host_<ctl>.json / host_float_<ctl>.json, and rec_<ctl>.bin, the host's
  record of every tick): RMSE, ARE, max error and energy within 1 %; in the
  fixed build the trace CRC over every tick's (sensor, reference, command)
  words equals the CRC of the host's record (bit for bit), and the metrics
  agree at every digit both print.
Standard library only.
"""
import argparse
import json
import os
import re
import sys
import zlib

KEYS = ("rmse_m", "are_pct", "max_abs_err_m", "energy_j")


def last_json(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = [ln.strip() for ln in f if ln.strip().startswith("{")]
    if not lines:
        raise ValueError(f"{path}: no JSON line")
    return json.loads(lines[-1]), lines[-1]


def decimals(text, key):
    m = re.search(r'"%s": (-?[0-9.]+)' % key, text)
    if not m or "." not in m.group(1):
        return 0
    return len(m.group(1).split(".")[1])


def check_boot(path, fails):
    with open(path, encoding="utf-8", errors="replace") as f:
        log = f.read()
    if "clock hsi 16 MHz (fallback: hse timeout, pll timeout)" not in log:
        fails.append(f"{path}: the clock line does not report the HSI fallback with its reason")
    if "ecu: mode RUN" not in log:
        fails.append(f"{path}: the loop never reached RUN")
    m = re.search(r"ecu: ticks (\d+) overruns (\d+) exec_us_max \d+ task_overruns (\d+) skipped (\d+) faults (\d+) "
                  r"wdg_feeds (\d+) iwdg_reloads (\d+) clock_failed (\d+)", log)
    if not m:
        fails.append(f"{path}: no diagnostics line")
        return
    ticks, ovr, tovr, skipped, faults, feeds, reloads, cf = (int(x) for x in m.groups())
    if ticks != 2000 or ovr or tovr or faults or cf != 3:
        fails.append(f"{path}: ticks {ticks} overruns {ovr}/{tovr} faults {faults} clock_failed {cf}")
    if reloads != feeds or feeds < ticks - 1:
        fails.append(f"{path}: {feeds} feeds requested, {reloads} watchdog reloads for {ticks} tasks")
    print(f"  boot: clock fallback reported, {ticks} tasks, {skipped} late periods, {reloads} watchdog reloads")


def check_fault(path, mode, fails):
    with open(path, encoding="utf-8", errors="replace") as f:
        log = f.read()
    firsts = log.count("fault-test: first start")
    m = re.search(r"fault-test: restarted, cause (\d+) exception (\d+) cfsr 0x([0-9a-f]+) sp 0x([0-9a-f]+) "
                  r"pc 0x([0-9a-f]+) ok", log)
    if firsts != 1 or not m:
        fails.append(f"{path}: {firsts} first starts, restart line {'found' if m else 'missing'}")
        return
    cause, exc, sp, pc = int(m.group(1)), int(m.group(2)), int(m.group(4), 16), int(m.group(5), 16)
    if mode == "stack" and not (cause == 5 and exc == 4 and 0x20000000 <= sp < 0x20000200):
        fails.append(f"{path}: cause {cause} exception {exc} sp 0x{sp:08x}: not an overflow into the guard")
    if mode == "crash" and not (cause == 4 and exc == 6 and 0x08000000 <= pc < 0x08100000):
        fails.append(f"{path}: cause {cause} exception {exc} pc 0x{pc:08x}: not a crash with its PC")
    print(f"  fault {mode}: reset and reported as cause {cause} (exception {exc}, sp 0x{sp:08x}, pc 0x{pc:08x})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--logs", required=True)
    ap.add_argument("--host", required=True)
    ap.add_argument("--ctls", required=True)
    a = ap.parse_args()
    fails = []
    check_boot(os.path.join(a.logs, "boot.log"), fails)
    for mode in ("stack", "crash"):
        check_fault(os.path.join(a.logs, f"fault-{mode}.log"), mode, fails)
    for build, hprefix in (("fixed", "host_"), ("float", "host_float_")):
        for c in a.ctls.split():
            try:
                t, ttext = last_json(os.path.join(a.logs, f"closed-{build}-{c}.log"))
                h, htext = last_json(os.path.join(a.host, f"{hprefix}{c}.json"))
            except (OSError, ValueError) as e:
                fails.append(f"closed {build} {c}: {e}")
                continue
            if t.get("build") != build or t.get("clock_failed") != 3 or t.get("faults", 1) != 0:
                fails.append(f"closed {build} {c}: build {t.get('build')}, clock_failed {t.get('clock_failed')}, "
                             f"faults {t.get('faults')}")
            if t["steps"] != h["steps"]:
                fails.append(f"closed {build} {c}: {t['steps']} steps, host {h['steps']}")
            worst = 0.0
            for k in KEYS:
                rel = abs(t[k] - h[k]) / abs(h[k]) if h[k] else abs(t[k])
                worst = max(worst, rel)
                if rel > 0.01:
                    fails.append(f"closed {build} {c}: {k} {t[k]} vs host {h[k]} ({100 * rel:.3f} %)")
                if build == "fixed":
                    d = min(decimals(ttext, k), decimals(htext, k))
                    if round(t[k], d) != round(h[k], d):
                        fails.append(f"closed fixed {c}: {k} {t[k]} vs host {h[k]} differ at {d} decimals")
            note = ""
            if build == "fixed":
                with open(os.path.join(a.host, f"rec_{c}.bin"), "rb") as f:
                    rec = f.read()
                n = int.from_bytes(rec[16:20], "little")
                host_crc = zlib.crc32(rec[32:32 + 12 * n])
                if n != t["trace_ticks"] or int(t["trace_crc"], 16) != host_crc:
                    fails.append(f"closed fixed {c}: trace {t['trace_ticks']} ticks crc {t['trace_crc']}, "
                                 f"host record {n} ticks crc 0x{host_crc:08x}")
                note = f", trace of {n} ticks bit-exact (crc 0x{host_crc:08x})"
            print(f"  closed {build} {c}: RMSE {t['rmse_m']:.9f} m vs host {h['rmse_m']:.9f} m, "
                  f"largest metric difference {100 * worst:.4f} %{note}")
    for f in fails:
        print("*** " + f)
    if fails:
        return 1
    print("  test-stm32 (QEMU): boot with the clock fallback, closed loop matches the host")
    return 0


if __name__ == "__main__":
    sys.exit(main())
