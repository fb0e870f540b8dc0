#!/usr/bin/env python3
"""`make test-vcan`: the tests of tests/vcan on a real SocketCAN interface.

This host's kernel has no CAN (socket(AF_CAN) fails with EAFNOSUPPORT), so the
tests run in a VM: virtme-ng boots Debian's stock kernel (linux-image-amd64,
which ships vcan.ko and can-raw.ko) under QEMU with this host's root file
system read-only, and runs scripts/vcan_guest.sh there.  That script creates
vcan0 and runs `python -m pytest tests/vcan` with ASSG_VCAN=1; the results
come back through a --rwdir (build/vcan/).  This script streams the VM's
console, prints the summary and exits with the guest's exit code.

On a host whose kernel has SocketCAN and a vcan0 (or that can create one: root
and the vcan module), the same guest script runs natively instead.

    scripts/vcan_vm.py [--timeout S] [--kernel /boot/vmlinuz-...] [--cpus N] [--vm] [-- pytest args]

The environment variables ASSG_VCAN_LOAD_S (the load test's length, default 60 s),
ASSG_VCAN_ACCEL (the ECU's clock in the VM, default 0.25) and ASSG_ECU_TEST_DROP_TX
(the ECU loses its N-th frame: the load test must then fail) reach the tests.

Needs (scripts/deps.sh installs them): linux-image-amd64, qemu-system-x86,
busybox-static (virtme-ng's initramfs), can-utils, and virtme-ng (PyPI, in
the venv).  KVM is not used (--disable-kvm): qemu aborts on MSR 0x10a with
KVM here; under TCG the boot takes ~20-30 s.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import selectors
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "vcan"
GUEST = ROOT / "scripts" / "vcan_guest.sh"
VENV_BIN = ROOT / ".venv" / "bin"
PASS_ENV = ("ASSG_VCAN_LOAD_S", "ASSG_VCAN_ACCEL", "ASSG_ECU_TEST_DROP_TX")


def log(msg: str) -> None:
    print(f"[vcan {time.monotonic() - T0:6.1f}s] {msg}", flush=True)


def host_has_socketcan() -> str | None:
    """Why the tests cannot run natively here, or None if they can."""
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.close()
    except (OSError, AttributeError) as e:
        return f"the host kernel has no SocketCAN ({e})"
    if Path("/sys/class/net/vcan0").exists():
        return None
    if os.geteuid() != 0:
        return "no vcan0 on the host, and creating one needs root"
    r = subprocess.run("modprobe vcan && ip link add dev vcan0 type vcan", shell=True, capture_output=True, text=True)
    if r.returncode != 0:
        return f"cannot create vcan0 on the host: {r.stderr.strip()}"
    return None


def newest_kernel() -> str | None:
    ks = sorted(glob.glob("/boot/vmlinuz-*"), key=lambda p: [int(x) if x.isdigit() else x
                                                              for x in p.replace("-", ".").split(".")])
    return ks[-1] if ks else None


def static_busybox() -> bool:
    for p in ("/bin/busybox", "/usr/bin/busybox", "/usr/lib/initramfs-tools/bin/busybox"):
        if os.path.exists(p):
            r = subprocess.run(["file", "-L", p], capture_output=True, text=True) if shutil.which("file") else None
            if r is None or "statically linked" in r.stdout:
                return True
    return False


def missing_vm_tools(kernel: str | None) -> list[str]:
    miss = []
    if kernel is None or not os.path.exists(kernel):
        miss.append("a kernel in /boot (Debian package linux-image-amd64)")
    if shutil.which("qemu-system-x86_64") is None:
        miss.append("qemu-system-x86_64 (Debian package qemu-system-x86)")
    if not (VENV_BIN / "vng").exists():
        miss.append("vng (virtme-ng, PyPI: pinned in requirements.txt)")
    if not static_busybox():
        miss.append("a static busybox (Debian package busybox-static)")
    if shutil.which("candump") is None:
        miss.append("candump (Debian package can-utils)")
    return miss


def run_streamed(argv: list[str], timeout: float, env: dict, prefix: str) -> int:
    """Run argv, print its output line by line with a prefix; kill it after timeout s."""
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                         env=env, cwd=ROOT, text=True, errors="replace", start_new_session=True)
    deadline = time.monotonic() + timeout
    sel = selectors.DefaultSelector()
    sel.register(p.stdout, selectors.EVENT_READ)
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            log(f"*** timeout after {timeout:.0f} s: stopping {argv[0]}")
            os.killpg(p.pid, 15)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)
                p.wait()
            return 124
        if sel.select(min(left, 1.0)):
            line = p.stdout.readline()
            if line == "":
                break
            print(f"{prefix}{line.rstrip()}", flush=True)
    return p.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds for the whole run (default 600)")
    ap.add_argument("--kernel", default=None, help="guest kernel (default: the newest /boot/vmlinuz-*)")
    ap.add_argument("--cpus", type=int, default=1,
                    help="guest CPUs (default 1: under TCG on a loaded 2-core host, 2 vCPUs were slower)")
    ap.add_argument("--memory", default="1G", help="guest memory (default 1G)")
    ap.add_argument("--vm", action="store_true", help="use the VM even if the host has SocketCAN")
    ap.add_argument("pytest_args", nargs="*", help="passed to pytest (after --)")
    a = ap.parse_args()

    if OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir(parents=True)
    for b in ("build/linux/can_echo", "build/linux/assg_ecu"):
        if not (ROOT / b).exists():
            log(f"*** {b} is not built (make can-echo fw-linux)")
            return 1

    why = "--vm given" if a.vm else host_has_socketcan()
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}:{env.get('PATH', '/usr/bin:/bin')}"  # vng calls virtme-run by name
    if why is None:
        log("the host has SocketCAN: running tests/vcan natively")
        rc = run_streamed(["bash", str(GUEST), str(OUT), *a.pytest_args], a.timeout, env, "")
    else:
        kernel = a.kernel or newest_kernel()
        miss = missing_vm_tools(kernel)
        if miss:
            log(f"*** {why}, and the VM needs: " + "; ".join(miss) + " (make deps)")
            return 1
        log(f"{why}: booting {kernel} with virtme-ng (QEMU TCG, {a.cpus} cpu(s), {a.memory})")
        # the VM does not inherit this environment: pass the tests' own knobs (ASSG_VCAN_LOAD_S,
        # ASSG_VCAN_ACCEL, the load test's fault injection ASSG_ECU_TEST_DROP_TX) on the command line
        knobs = [f"{k}={v}" for k, v in sorted(os.environ.items()) if k in PASS_ENV]
        guest_cmd = " ".join(shlex.quote(x) for x in ["env", *knobs, "bash", str(GUEST), str(OUT), *a.pytest_args])
        argv = [str(VENV_BIN / "vng"), "--run", kernel, "--user", "root", "--disable-kvm",
                "--cpus", str(a.cpus), "--memory", a.memory, "--rwdir", str(OUT), "--exec", guest_cmd]
        log(" ".join(shlex.quote(x) for x in argv))
        vng_rc = run_streamed(argv, a.timeout, env, "[vm] ")
        log(f"vng exited with {vng_rc}")
        rc_file = OUT / "rc"
        if not rc_file.exists():
            log(f"*** the VM did not finish the tests (no {rc_file}): boot failure or timeout")
            return 1
        rc = int(rc_file.read_text().strip() or "1")
    # pytest's last line: "==== 6 passed in 8.61s ===="
    summary = [ln for ln in (OUT / "pytest.log").read_text().splitlines()
               if re.fullmatch(r"=+ .* in [0-9.]+s( \([0-9:]+\))? =+", ln.strip())] \
        if (OUT / "pytest.log").exists() else []
    log(f"tests/vcan: {summary[-1].strip('= ') if summary else 'no summary'}; exit code {rc}; "
        f"logs in {OUT.relative_to(ROOT)}/")
    bench = OUT / "bench_vcan.md"
    if rc == 0 and bench.exists():  # the load test's figures (tests/vcan/test_ecu_vcan.py): wall-clock, not committed
        log(f"{bench.relative_to(ROOT)}: " + " ".join(bench.read_text().split())[:400])
    return rc


T0 = time.monotonic()
if __name__ == "__main__":
    sys.exit(main())
