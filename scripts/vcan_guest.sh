#!/usr/bin/env bash
# The test run of `make test-vcan` on a machine with SocketCAN: inside the VM that
# scripts/vcan_vm.py boots, or natively.  Creates vcan0 (unless it exists), then
# runs tests/vcan with pytest.  Results go to OUT (the VM's --rwdir):
#   OUT/pytest.log, OUT/junit.xml, whatever the tests leave, and OUT/rc (the exit code).
#
#   scripts/vcan_guest.sh OUT [pytest args ...]
set -u
OUT=$1
shift
ROOT=$(cd "$(dirname "$0")/.." && pwd)
VENV_PY=$ROOT/.venv/bin/python   # by full path: PATH differs in the VM
IFACE=vcan0
t0=$(date +%s%N)
say() { local ms=$((($(date +%s%N) - t0) / 1000000)); printf '[guest %4d.%01ds] %s\n' $((ms / 1000)) $((ms % 1000 / 100)) "$*"; }
fail() { say "$*"; echo 1 > "$OUT/rc"; exit 1; }

say "kernel $(uname -r), $(nproc) cpu(s)"
if [ ! -e /sys/class/net/$IFACE ]; then
    modprobe vcan || fail "modprobe vcan failed"
    ip link add dev $IFACE type vcan || fail "ip link add dev $IFACE type vcan failed"
fi
ip link set up $IFACE || fail "ip link set up $IFACE failed"
ip link set up lo 2>/dev/null || true
say "$(ip -br link show $IFACE)"

cd "$ROOT"
export ASSG_VCAN=1 ASSG_VCAN_IFACE=$IFACE ASSG_VCAN_OUT=$OUT PYTHONDONTWRITEBYTECODE=1
say "$VENV_PY -m pytest tests/vcan $*"
"$VENV_PY" -m pytest -p no:cacheprovider -v -rs --junitxml="$OUT/junit.xml" tests/vcan "$@" 2>&1 | tee "$OUT/pytest.log"
rc=${PIPESTATUS[0]}
say "pytest exit code $rc"
echo "$rc" > "$OUT/rc"
exit "$rc"
