#!/usr/bin/env python3
"""Check the processor-in-the-loop results of `make test-target` and write
results/bench_target.md.

    pil_check.py --pil DIR --ctls "pid fpid smcpid assg" --closed "assg" \
                 --sizes a.elf,b.elf --size-tool arm-none-eabi-size --stack stack_report.txt --out FILE

DIR holds what the make rules left there:
  host_<ctl>.json      metrics of the host's virtual ECU (fixed build, --accel 0)
  rec_<ctl>.bin        the host's record (sensor value, reference, command per tick)
  replay-<core>.log    the replay images' console: one line per record
  closed-<ctl>.log     the closed-loop image's metrics (JSON), fixed build
  closed-float-<ctl>.log, host_float_<ctl>.json   the same for the float build
  bench-<core>-<build>.log  instruction counts per step

Fails (exit 1) unless every record replays bit-exact on every core (the
target's CRC-32 of the command sequence must also equal the CRC of the
host's record) and the target's RMSE is within 1 % of the host's.
Standard library only.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import zlib



def rec_crc(path):
    """CRC-32 of the command column of a record (as the target computes it)."""
    with open(path, "rb") as f:
        data = f.read()
    n = int.from_bytes(data[16:20], "little")
    crc = 0
    for k in range(n):
        off = 32 + 12 * k + 8
        crc = zlib.crc32(data[off:off + 4], crc)
    return crc, n


def sizes(elf, tool):
    out = subprocess.run([tool, "-A", elf], check=True, capture_output=True, text=True).stdout
    sec = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) >= 3 and p[0].startswith(".") and p[1].isdigit():
            sec[p[0]] = int(p[1])
    flash = sum(sec.get(s, 0) for s in (".text", ".ARM.exidx", ".ARM.extab", ".data"))
    return flash, sec.get(".stack", 0), sec.get(".data", 0), sec.get(".bss", 0) + sec.get(".noinit", 0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pil", required=True)
    ap.add_argument("--ctls", required=True)
    ap.add_argument("--closed", required=True)
    ap.add_argument("--sizes", default="")
    ap.add_argument("--size-tool", default="arm-none-eabi-size")
    ap.add_argument("--stack", default="")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    ctls = a.ctls.split()
    failures = []
    md = ["# Cost and size on the target (Cortex-M, QEMU mps2-an386)", "",
          "Written by `make test-target` (firmware/tools/pil_check.py). Method and images: docs/firmware_reference.md.", ""]

    # ---- sizes ------------------------------------------------------------
    if a.sizes:
        md += ["## Image sizes", "",
               "Flash = .text + .ARM.exidx + .data (load image); RAM = .stack + .data + .bss. Budgets of the "
               "product images with all eight controllers: flash <= 64 KiB, RAM <= 8 KiB (the product linker "
               "scripts product.ld and product-m0.ld have exactly these regions, so an image over budget does not "
               "link; the M4F budget was 32 KiB until the reference limiter of issue 25).", "",
               "| image | core, build | flash [B] | RAM [B] (stack + data + bss) | budget |",
               "|---|---|---:|---:|---|"]
        for elf in a.sizes.split(","):
            flash, stack, data, bss = sizes(elf, a.size_tool)
            core = "Cortex-M0+, fixed" if "m0plus" in elf else ("Cortex-M4F, float" if "float" in elf
                                                               else "Cortex-M4F, fixed")
            fl_budget = 65536
            ok = flash <= fl_budget and stack + data + bss <= 8192
            md.append(f"| `{os.path.basename(elf)}` | {core} | {flash} | {stack + data + bss} "
                      f"({stack} + {data} + {bss}) | {'within' if ok else 'OVER'} {fl_budget // 1024} KiB / 8 KiB |")
        md.append("")
    if a.stack and os.path.exists(a.stack):
        md += ["## Worst-path stack", "", "From -fstack-usage / -fcallgraph-info=su (scripts/stack_report.py): "
               "the deepest path from the reset handler plus every interrupt handler with its exception frame.", ""]
        with open(a.stack) as f:
            for line in f:
                if line.startswith("WORST"):
                    md.append("- " + line.strip()[6:])
        md.append("")

    # ---- bit-exact replay ----------------------------------------------------
    md += ["## Bit-exact replay", "",
           "The host's fixed-point virtual ECU (`build/linux/assg_ecu --accel 0 --record`) ran the paper's "
           "sinusoid (scenarios/sine.ini) on the plant; the image replays the recorded sensor values through "
           "the same application and compares the reference and the motor command of every tick, bit for bit. "
           "CRC-32 of the command sequence: the target's, and the host record's.", "",
           "| core | controller | ticks | command mismatches | reference mismatches | CRC-32 target | CRC-32 host | result |",
           "|---|---|---:|---:|---:|---|---|---|"]
    for core in ("m4", "m0plus"):
        log = os.path.join(a.pil, f"replay-{core}.log")
        text = open(log).read() if os.path.exists(log) else ""
        for c in ctls:
            m = re.search(rf"replay {c}: ticks (\d+) run_tick (\d+) command_mismatches (\d+) "
                          rf"reference_mismatches (\d+) crc32_u 0x([0-9a-f]+) (BIT-EXACT|DIFFERENT)", text)
            host_crc, n = rec_crc(os.path.join(a.pil, f"rec_{c}.bin"))
            if not m:
                failures.append(f"replay {core} {c}: no result")
                md.append(f"| {core} | {c} | - | - | - | - | 0x{host_crc:08x} | missing |")
                continue
            tcrc = int(m.group(5), 16)
            ok = m.group(6) == "BIT-EXACT" and tcrc == host_crc and int(m.group(1)) == n
            if not ok:
                failures.append(f"replay {core} {c}: not bit-exact")
            md.append(f"| {'Cortex-M4F' if core == 'm4' else 'Cortex-M0+'} | {c} | {m.group(1)} | {m.group(3)} | "
                      f"{m.group(4)} | 0x{tcrc:08x} | 0x{host_crc:08x} | {'bit-exact' if ok else 'DIFFERENT'} |")
    md.append("")

    # ---- closed loop ----------------------------------------------------------
    md += ["## Closed loop on the target", "",
           "The application and the EHA plant (host_sim, double precision in software on the M4F) run the "
           "sinusoid in QEMU on the virtual clock; RMSE against the host's virtual ECU of the same build "
           "(same code, x86-64). The fixed build's commands are also bit-exact (above); the float build's "
           "are not bit-identical to the host's (another compiler and C library round float and double "
           "expressions differently in their last bits), so only its closed-loop metrics are compared.", "",
           "| build | controller | RMSE target [m] | RMSE host [m] | difference | max error target [m] | within 1 % |",
           "|---|---|---:|---:|---:|---:|---|"]
    for build, log_prefix, host_prefix in (("fixed", "closed-", "host_"), ("float", "closed-float-", "host_float_")):
        for c in a.closed.split():
            try:
                with open(os.path.join(a.pil, f"{log_prefix}{c}.log")) as f:
                    t = json.loads([ln for ln in f if ln.startswith("{")][-1])
                with open(os.path.join(a.pil, f"{host_prefix}{c}.json")) as f:
                    h = json.loads(f.read().strip().splitlines()[-1])
            except (OSError, IndexError, ValueError) as e:
                failures.append(f"closed {build} {c}: {e}")
                continue
            if t.get("build") != build:
                failures.append(f"closed {build} {c}: the image reports build {t.get('build')!r}")
            rel = abs(t["rmse_m"] - h["rmse_m"]) / h["rmse_m"]
            ok = rel <= 0.01 and t.get("faults", 1) == 0
            if not ok:
                failures.append(f"closed {build} {c}: RMSE {t['rmse_m']} vs host {h['rmse_m']} ({100 * rel:.3f} %)")
            md.append(f"| {build} | {c} | {t['rmse_m']:.9f} | {h['rmse_m']:.9f} | {100 * rel:.4f} % | "
                      f"{t['max_abs_err_m']:.9f} | {'yes' if ok else 'NO'} |")
    md.append("")

    # ---- cost -------------------------------------------------------------------
    rows = {}
    for name in sorted(os.listdir(a.pil)):
        if not (name.startswith("bench-") and name.endswith(".log")):
            continue
        for line in open(os.path.join(a.pil, name)):
            m = re.match(r"bench (\S+) (\S+) (\S+) instructions_per_step ([0-9.]+)", line)
            if m:
                rows[(m.group(1), m.group(2), m.group(3))] = float(m.group(4))
    md += ["## Instructions per controller step", "",
           "QEMU `-icount shift=0`: one guest instruction is 1 ns of virtual time, and SysTick (processor clock, "
           "25 MHz) counts one tick per 40 instructions (QEMU does not emulate the DWT cycle counter); each image "
           "first checks this on a loop of known length.  Per controller: the library's step on the recorded "
           "sinusoid, run N = 2000 and 2N times from a fresh instance, (count(2N) - count(N)) / N, minus the same "
           "loop around an empty step function: the instructions inside the step function in steady state, as "
           "`make bench` counts them with callgrind on x86-64.  `app tick` is the whole control task "
           "(ecu_app_tick with ASSG: HAL calls, monitors, reference, controller, bumpless output).  "
           "pid_ff, assg_ff and adrc also get r' and r'' (the record's reference differenced: inside their "
           "bounds); smithpid runs at a delay of 10 control periods (its step costs O(d); at 0 it is the PID).  "
           "Instructions, not cycles; the figures repeat exactly from run to run.", "",
           "| controller | Cortex-M4F fixed | Cortex-M4F float | Cortex-M0+ fixed |", "|---|---:|---:|---:|"]
    labels = {"app_tick_assg": "app tick (ASSG)", "assg.sgp": "  of ASSG: smart grey predictor",
              "assg.aspid": "  of ASSG: ASPID", "assg.gm11_fit_predict": "  one GM(1,1) push + fit + predict",
              "assg.gm11_push_fit": "  one GM(1,1) push + fit", "assg.gm11_push": "  one GM(1,1) push",
              "assg.fuzzy_eval": "  one fuzzy evaluation (APS) with one input scaling"}
    parts = ["assg.sgp", "assg.aspid", "assg.gm11_fit_predict", "assg.gm11_push_fit", "assg.gm11_push",
             "assg.fuzzy_eval", "app_tick_assg"]
    labels.update({"pid_ff": "pid_ff", "assg_ff": "assg_ff", "adrc": "adrc",
                   "smithpid_d10": "smithpid (delay 10 periods)"})
    new = ["pid_ff", "assg_ff", "adrc", "smithpid_d10"]  # issue 20's controllers (pil_bench.c)
    for c in ctls + new + parts:
        vals = [rows.get((core, build, c)) for core, build in
                (("cortex-m4", "fixed"), ("cortex-m4", "float"), ("cortex-m0plus", "fixed"))]
        if all(v is None for v in vals):
            continue
        label = labels.get(c, c)
        md.append(f"| {label} | " + " | ".join("-" if v is None else f"{v:.1f}" for v in vals) + " |")
    assg = rows.get(("cortex-m4", "fixed", "assg"))
    md.append("")
    if assg is not None:
        # the 1,500-instruction goal was retired (docs/notes/firmware_cost.md); the share of a core is what a user sizes
        md.append(f"An ASSG step in fixed point on the Cortex-M4 takes {assg:.1f} instructions: "
                  f"{assg * 1000 / 168e6 * 100:.2f} % of a 168 MHz core at 1 kHz, at one cycle per instruction.")
        md.append("")
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    with open(a.out, "w") as f:
        f.write("\n".join(md) + "\n")
    print("\n".join(md))
    if failures:
        for x in failures:
            print(f"*** {x}", file=sys.stderr)
        return 1
    print(f"  test-target: every record bit-exact, closed-loop RMSE within 1 %; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
