#!/usr/bin/env bash
# Installs what the build and the tests need on Debian 12, if it is missing:
# Debian packages (apt-get, through sudo when not root) and the pinned Python
# venv in .venv.  Safe to run again: it only acts on what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

# make test-vcan boots a stock kernel with vcan.ko in QEMU (scripts/vcan_vm.py): linux-image-amd64,
# qemu-system-x86, and busybox-static for virtme-ng's initramfs; can-utils for candump/cansend.
APT_PKGS="build-essential clang clang-tidy cppcheck valgrind libcmocka-dev libinih-dev
  libmsgpack-dev libfixmath-dev gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
  python3 python3-venv can-utils linux-image-amd64 qemu-system-x86 busybox-static"

missing=""
for t in gcc clang clang-tidy cppcheck valgrind arm-none-eabi-gcc qemu-system-arm python3 \
         qemu-system-x86_64 candump cansend; do
    command -v "$t" >/dev/null 2>&1 || missing="$missing $t"
done
for h in /usr/include/cmocka.h /usr/include/ini.h /usr/include/msgpack.h /usr/include/libfixmath/fix16.h \
         /usr/lib/arm-none-eabi/include/stdio.h; do
    [ -e "$h" ] || missing="$missing $h"
done
ls /boot/vmlinuz-* >/dev/null 2>&1 || missing="$missing /boot/vmlinuz-*"
# virtme-ng wants a statically linked busybox (the busybox package's is dynamic)
if [ ! -e /bin/busybox ] || ldd /bin/busybox >/dev/null 2>&1; then missing="$missing busybox-static"; fi
if [ -n "$missing" ]; then
    echo "deps: missing:$missing"
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "deps: installing Debian packages (apt-get)"
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    # shellcheck disable=SC2086
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $APT_PKGS
fi

if [ ! -f .venv/.stamp ] || [ requirements.txt -nt .venv/.stamp ]; then
    echo "deps: creating the Python venv .venv from requirements.txt"
    python3 -m venv .venv
    .venv/bin/pip install -q --upgrade pip >/dev/null
    .venv/bin/pip install -q -r requirements.txt
    .venv/bin/pip install -q --no-build-isolation --no-deps -e tools  # assg_tools + CLIs assg-ctl/-log/-monitor/-plot (docs/tools.md)
    touch .venv/.stamp
fi
echo "deps: ok"
