#!/usr/bin/env python3
"""Flash and RAM of the STM32F405 product image against its budgets.

    st_budget.py --elf IMAGE.elf --size arm-none-eabi-size --flash-budget 65536 --ram-budget 16384

flash = every allocated section that is loaded from flash (.isr_vector, .text0,
.text, .ARM.*, and the load image of .data); RAM = .stack + .data + .bss +
.noinit.  The linker regions of product.ld already refuse an image over a
budget; this prints the margins.  Standard library only.
"""
import argparse
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elf", required=True)
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--flash-budget", type=int, required=True)
    ap.add_argument("--ram-budget", type=int, required=True)
    a = ap.parse_args()
    out = subprocess.run([a.size, "-A", a.elf], check=True, capture_output=True, text=True).stdout
    sec = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 3 and f[0].startswith(".") and f[1].isdigit():
            sec[f[0]] = int(f[1])
    flash = sum(v for k, v in sec.items() if k in (".isr_vector", ".text0", ".text", ".ARM.extab", ".ARM.exidx", ".data"))
    ram = sum(sec.get(k, 0) for k in (".stack", ".data", ".bss", ".noinit"))
    ok = flash <= a.flash_budget and ram <= a.ram_budget
    print(f"  {a.elf}: flash {flash} B of {a.flash_budget} (sector 0: {sec.get('.isr_vector', 0) + sec.get('.text0', 0)} B), "
          f"RAM {ram} B of {a.ram_budget} (stack {sec.get('.stack', 0)}, data {sec.get('.data', 0)}, "
          f"bss {sec.get('.bss', 0) + sec.get('.noinit', 0)})  {'within budget' if ok else 'OVER BUDGET'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
