#!/usr/bin/env python3
"""What `make flash` can be checked for without a board (make test-stm32).

    st_flash_check.py --make make --elf build/stm32f405/assg_ecu.elf --hex build/stm32f405/assg_ecu.hex \
                      --openocd openocd --st-flash st-flash --readelf arm-none-eabi-readelf

* The command lines: `make FLASH_DRY_RUN=1 flash` prints the OpenOCD command
  (ST-LINK interface, STM32F4 target, program + verify + reset of the ELF),
  `make FLASH_DRY_RUN=1 FLASH_TOOL=stlink flash` the st-flash one (the Intel
  HEX, reset after writing).
* The configuration: OpenOCD parses interface/stlink.cfg and
  target/stm32f4x.cfg from its own script directory and stops before it
  looks for a probe (`-c shutdown`); a misspelt file fails here.
* The image: every loadable segment of the ELF (and every record of the HEX)
  lies in flash sectors 0, 3 or 4, so that programming never touches the
  parameter store in sectors 1-2.
* st-flash answers --version.
A tool that is not installed fails the check, naming its package
(`make deps` installs openocd and stlink-tools).  Nothing here talks to a board.
Standard library only.
"""
import argparse
import shlex
import shutil
import subprocess
import sys

STORE = (0x08004000, 0x0800C000)  # sectors 1 and 2
FLASH = (0x08000000, 0x08020000)  # sectors 0..4 (the image's 64 KiB budget lies in 0, 3, 4)


def dry_run(make, extra):
    out = subprocess.run([*shlex.split(make), "--no-print-directory", "-s", "FLASH_DRY_RUN=1", *extra, "flash"],
                         check=True, capture_output=True, text=True).stdout
    return shlex.split(out.strip().splitlines()[-1])


def check_ranges(ranges, what, fails):
    for lo, hi in ranges:
        if hi <= lo:
            continue
        if lo < FLASH[0] or hi > FLASH[1]:
            fails.append(f"{what}: 0x{lo:08x}-0x{hi:08x} is outside sectors 0-4")
        if lo < STORE[1] and hi > STORE[0]:
            fails.append(f"{what}: 0x{lo:08x}-0x{hi:08x} overlaps the parameter store (sectors 1-2)")


def elf_ranges(readelf, elf):
    out = subprocess.run([readelf, "-lW", elf], check=True, capture_output=True, text=True).stdout
    ranges = []
    for line in out.splitlines():
        f = line.split()
        if f and f[0] == "LOAD" and int(f[5], 16) > 0:  # PhysAddr, FileSiz
            ranges.append((int(f[3], 16), int(f[3], 16) + int(f[4], 16)))
    return ranges


def hex_ranges(path):
    base, ranges = 0, []
    with open(path) as f:
        for line in f:
            line = line.strip()
            n, addr, typ = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
            if typ == 4:
                base = int(line[9:13], 16) << 16
            elif typ == 0:
                ranges.append((base + addr, base + addr + n))
    return ranges


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--make", default="make")
    ap.add_argument("--elf", required=True)
    ap.add_argument("--hex", required=True)
    ap.add_argument("--openocd", default="openocd")
    ap.add_argument("--st-flash", default="st-flash")
    ap.add_argument("--readelf", default="arm-none-eabi-readelf")
    a = ap.parse_args()
    fails = []

    cmd = dry_run(a.make, [])
    want = [a.openocd, "-f", "interface/stlink.cfg", "-f", "target/stm32f4x.cfg", "-c",
            f"program {a.elf} verify reset exit"]
    if cmd != want:
        fails.append(f"make flash runs {cmd}, expected {want}")
    cmd_st = dry_run(a.make, ["FLASH_TOOL=stlink"])
    want_st = [a.st_flash, "--reset", "--format", "ihex", "write", a.hex]
    if cmd_st != want_st:
        fails.append(f"make FLASH_TOOL=stlink flash runs {cmd_st}, expected {want_st}")
    print(f"  flash: {' '.join(shlex.quote(x) for x in cmd)}")
    print(f"  flash (stlink): {' '.join(shlex.quote(x) for x in cmd_st)}")

    check_ranges(elf_ranges(a.readelf, a.elf), a.elf, fails)
    check_ranges(hex_ranges(a.hex), a.hex, fails)

    if shutil.which(a.openocd):
        # the configuration files of the command make runs, not of the expectation above
        cfgs = [x for i, x in enumerate(cmd) if i > 0 and cmd[i - 1] == "-f"]
        r = subprocess.run([a.openocd, *[y for c in cfgs for y in ("-f", c)], "-c", "shutdown"],
                           capture_output=True, text=True, timeout=60)
        if r.returncode != 0 or "shutdown command invoked" not in r.stderr + r.stdout:
            fails.append(f"openocd does not take its configuration: {(r.stderr + r.stdout).strip()[-300:]}")
        else:
            print(f"  openocd: {' and '.join(cfgs)} found and parsed")
    else:
        fails.append(f"{a.openocd} is not installed: make deps (Debian package openocd)")
    if shutil.which(a.st_flash):
        r = subprocess.run([a.st_flash, "--version"], capture_output=True, text=True, timeout=30)
        if r.returncode != 0:
            fails.append(f"{a.st_flash} --version failed")
        else:
            print(f"  st-flash: {r.stdout.strip() or r.stderr.strip()}")
    else:
        fails.append(f"{a.st_flash} is not installed: make deps (Debian package stlink-tools)")
    for f in fails:
        print("*** " + f)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
