#!/usr/bin/env bash
# Installs what the build and the tests need on Debian 12, if it is missing, and
# checks it by doing what the suites do: compiling and linking against each
# header and library, linking a libFuzzer target, building for the Cortex-M
# with newlib, asking QEMU for its machines, and letting virtme-ng prepare a VM
# (--dry-run). A probe that fails names its Debian package; the missing packages
# are installed with apt-get (through sudo when not root), then every probe runs
# again and any that still fails is named before a suite starts.
#
#   scripts/deps.sh            install what is missing, then check
#   scripts/deps.sh --check    only check; exit 1 naming what is missing
#
# The Python side is a pinned venv in .venv (requirements.txt), rebuilt when
# requirements.txt is newer than .venv/.stamp. Safe to run again: it only acts
# on what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

CHECK_ONLY=0
[ "${1:-}" = "--check" ] && CHECK_ONLY=1

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

CLANG_MAJOR=14   # Debian 12's clang; its libFuzzer and sanitizer runtimes are in libclang-rt-14-dev

# --- probes: each one returns 0 when what a suite does works -----------------
cprog() { # cprog FILE.c 'includes' 'body': a small C program
    printf '%b\nint main(void) { %s return 0; }\n' "$2" "$3" > "$1"
}
probe_gcc() {          # every host build; ASan+UBSan variants (libasan, libubsan come with gcc)
    cprog "$TMP/a.c" '#include <math.h>\n#include <stdio.h>' 'printf("%f", sqrt(2.0));' &&
    gcc -std=c99 -O2 "$TMP/a.c" -lm -o "$TMP/a" && "$TMP/a" >/dev/null &&
    gcc -std=c99 -fsanitize=address,undefined "$TMP/a.c" -lm -o "$TMP/a-san" && "$TMP/a-san" >/dev/null
}
probe_clang() {        # the clang variants of the unit tests
    cprog "$TMP/b.c" '#include <stdio.h>' 'puts("");' && clang -std=c99 "$TMP/b.c" -o "$TMP/b"
}
probe_fuzzer() {       # make fuzz: a libFuzzer target with ASan and UBSan
    printf '#include <stddef.h>\n#include <stdint.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\n%s\n' \
        'int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }' > "$TMP/f.c" &&
    clang -g -O1 -fsanitize=fuzzer,address,undefined "$TMP/f.c" -o "$TMP/f" && "$TMP/f" -runs=10 >/dev/null 2>&1
}
probe_lib() {          # probe_lib 'includes' 'body' -lNAME: compile, link and run against a library
    cprog "$TMP/l.c" "$1" "$2" && gcc -std=c99 "$TMP/l.c" "$3" -lm -o "$TMP/l" && "$TMP/l" >/dev/null
}
probe_cmocka()  { probe_lib '#include <stdarg.h>\n#include <stddef.h>\n#include <setjmp.h>\n#include <stdint.h>\n#include <cmocka.h>' \
                            '(void)_cmocka_run_group_tests;' -lcmocka; }
probe_msgpack() { probe_lib '#include <msgpack.h>' 'msgpack_sbuffer b; msgpack_sbuffer_init(&b); msgpack_sbuffer_destroy(&b);' -lmsgpackc; }
probe_fixmath() { probe_lib '#include <libfixmath/fix16.h>' '(void)fix16_mul(fix16_one, fix16_one);' -llibfixmath; }
probe_arm() {          # make lib-arm / firmware: newlib for the M4F (hard float) and the M0+
    cprog "$TMP/m.c" '#include <stdio.h>\n#include <string.h>\n#include <math.h>' \
        'char s[8]; (void)snprintf(s, sizeof s, "%d", 1); (void)sqrtf(2.0f);' &&
    arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 --specs=nosys.specs \
        "$TMP/m.c" -lm -o "$TMP/m4.elf" &&
    arm-none-eabi-gcc -mcpu=cortex-m0plus -mthumb --specs=nosys.specs "$TMP/m.c" -lm -o "$TMP/m0.elf"
}
probe_qemu_arm() {     # make test-target: the MPS2-AN386 machine
    qemu-system-arm -machine help 2>/dev/null | grep -q '^mps2-an386 '
}
probe_lint()     { cppcheck --version >/dev/null && clang-tidy --version >/dev/null; }
probe_valgrind() { valgrind --tool=callgrind --callgrind-out-file=/dev/null true >/dev/null 2>&1; }
probe_pyvenv()   { python3 -c 'import ensurepip, venv' 2>/dev/null; }
probe_canutils() { command -v candump >/dev/null && command -v cansend >/dev/null && command -v cangen >/dev/null; }
kernel_image() {       # the newest stock kernel that has vcan.ko
    local k v
    for k in $(ls -v /boot/vmlinuz-* 2>/dev/null | tac); do
        v=${k#/boot/vmlinuz-}
        ls "/lib/modules/$v/kernel/drivers/net/can/vcan.ko"* >/dev/null 2>&1 && { echo "$k"; return 0; }
    done
    return 1
}
probe_kernel()   { kernel_image >/dev/null; }
probe_qemu_x86() { qemu-system-x86_64 --version >/dev/null 2>&1; }
# virtme-ng runs `file` on the kernel and on busybox (which must be statically linked),
# `strings` as a fallback, and the guest script runs modprobe and ip on this root file system.
probe_file()     { command -v file >/dev/null && command -v strings >/dev/null; }
probe_busybox()  { [ -x /bin/busybox ] && ! ldd /bin/busybox >/dev/null 2>&1; }
probe_guest()    { command -v ip >/dev/null && command -v modprobe >/dev/null; }
# make flash and its board-less check (flash-check): OpenOCD must find and parse the ST-LINK and
# STM32F4 scripts the flash command names; st-flash must run.
probe_openocd()  { openocd -f interface/stlink.cfg -f target/stm32f4x.cfg -c shutdown 2>&1 | grep -q "shutdown command invoked"; }
probe_stflash()  { st-flash --version >/dev/null 2>&1; }

# probe  package(s)  what-needs-it
PROBES=(
    "probe_gcc|build-essential|every host build, the ASan+UBSan variants"
    "probe_clang|clang|the clang variants of the unit tests"
    "probe_fuzzer|clang libclang-rt-$CLANG_MAJOR-dev|make fuzz (libFuzzer, ASan and UBSan runtimes)"
    "probe_cmocka|libcmocka-dev|the cmocka test suites"
    "probe_msgpack|libmsgpack-dev|the udp_multicast transport"
    "probe_fixmath|libfixmath-dev|test_scalar's reference"
    "probe_arm|gcc-arm-none-eabi libnewlib-arm-none-eabi|make lib-arm, make firmware"
    "probe_qemu_arm|qemu-system-arm|make test-target (QEMU mps2-an386)"
    "probe_lint|cppcheck clang-tidy|make lint"
    "probe_valgrind|valgrind|make bench, the callgrind counts"
    "probe_pyvenv|python3 python3-venv|the Python venv"
    "probe_canutils|can-utils|make test-vcan (candump, cansend, cangen)"
    "probe_kernel|linux-image-amd64|make test-vcan (a stock kernel with vcan.ko)"
    "probe_qemu_x86|qemu-system-x86|make test-vcan (the VM)"
    "probe_file|file binutils|make test-vcan (virtme-ng runs file and strings)"
    "probe_busybox|busybox-static|make test-vcan (virtme-ng's initramfs needs a static busybox)"
    "probe_guest|iproute2 kmod|make test-vcan (the guest creates vcan0 with modprobe and ip)"
    "probe_openocd|openocd|make flash, make flash-check (OpenOCD with its stlink and stm32f4x scripts)"
    "probe_stflash|stlink-tools|make flash FLASH_TOOL=stlink, make flash-check (st-flash)"
)

run_probes() { # prints "pkgs|why" for each failing probe
    local entry fn pkgs why
    for entry in "${PROBES[@]}"; do
        IFS='|' read -r fn pkgs why <<<"$entry"
        if ! "$fn" >"$TMP/probe.log" 2>&1; then
            echo "$pkgs|$why"
        fi
    done
}

failed=$(run_probes)
if [ -n "$failed" ]; then
    echo "deps: missing:"
    echo "$failed" | sed 's/^\([^|]*\)|\(.*\)/  \2: Debian package(s) \1/'
    if [ "$CHECK_ONLY" = 1 ]; then exit 1; fi
    pkgs=$(echo "$failed" | cut -d'|' -f1 | tr ' ' '\n' | sort -u | tr '\n' ' ')
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "deps: apt-get install $pkgs"
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    # shellcheck disable=SC2086
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs >/dev/null
    failed=$(run_probes)
    if [ -n "$failed" ]; then
        echo "deps: still failing after the install (see above for the package names):" >&2
        echo "$failed" | sed 's/^\([^|]*\)|\(.*\)/  \2 (\1)/' >&2
        exit 1
    fi
fi

# make test's virtual ECU tests join IPv4 multicast groups (python-can's udp_multicast); they fail, not skip,
# on a host without a route for 224.0.0.0/4 (docs/testing.md). Such a host gets one on the loopback, until
# the next boot: the groups are only used between processes of this host.
mcast_ok() {
    python3 -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton("239.74.163.2") + socket.inet_aton("0.0.0.0"))' 2>/dev/null
}
if ! mcast_ok; then
    if [ "$CHECK_ONLY" = 1 ]; then
        echo "deps: no IPv4 multicast route (the virtual ECU tests need one: ip route add 224.0.0.0/4 dev lo)"
        exit 1
    fi
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "deps: no IPv4 multicast route: ip route add 224.0.0.0/4 dev lo (until the next boot)"
    $SUDO ip route add 224.0.0.0/4 dev lo || { echo "deps: could not add the multicast route" >&2; exit 1; }
    mcast_ok || { echo "deps: IPv4 multicast still unavailable after adding the route" >&2; exit 1; }
fi

if [ ! -f .venv/.stamp ] || [ requirements.txt -nt .venv/.stamp ] || [ tools/pyproject.toml -nt .venv/.stamp ]; then
    if [ "$CHECK_ONLY" = 1 ]; then echo "deps: the venv .venv is missing or older than requirements.txt"; exit 1; fi
    echo "deps: creating the Python venv .venv from requirements.txt"
    python3 -m venv .venv
    .venv/bin/pip install -q --upgrade pip >/dev/null
    .venv/bin/pip install -q -r requirements.txt
    .venv/bin/pip install -q --no-build-isolation --no-deps -e tools >/dev/null 2>&1 \
        || .venv/bin/pip install --no-build-isolation --no-deps -e tools  # assg_tools + CLIs (docs/tools.md)
    touch .venv/.stamp
fi

# virtme-ng's own preparation of a VM, without booting it: it checks the kernel, busybox and
# its initramfs tools the way make test-vcan will use them.
if k=$(kernel_image) && ! PATH="$PWD/.venv/bin:$PATH" .venv/bin/vng --run "$k" --user root --disable-kvm \
        --dry-run -- true >"$TMP/vng.log" 2>&1; then
    echo "deps: virtme-ng cannot prepare a VM (make test-vcan would fail):" >&2
    tail -n 5 "$TMP/vng.log" >&2
    exit 1
fi
echo "deps: ok"
