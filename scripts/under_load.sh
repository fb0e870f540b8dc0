#!/usr/bin/env bash
# Runs make targets RUNS times in a row while CPU-bound processes compete for
# every core (stress-ng --cpu N if installed, else N busy loops), and says how
# each run ended. The proof that a suite passes on a busy machine.
#
#   scripts/under_load.sh RUNS TARGET...      e.g. scripts/under_load.sh 5 test-python test-vcan
#
# HOGS (default: the number of cores) sets the competing processes. Logs go to
# build/load-logs/TARGET.RUN.log. Exit status 1 if any run failed.
set -uo pipefail
cd "$(dirname "$0")/.."
runs=$1
shift
hogs=${HOGS:-$(nproc)}
logs=build/load-logs
mkdir -p "$logs"
hog_pids=()
if command -v stress-ng >/dev/null; then
    stress-ng --cpu "$hogs" --quiet &
    hog_pids+=($!)
    what="stress-ng --cpu $hogs"
else
    for _ in $(seq "$hogs"); do (while :; do :; done) & hog_pids+=($!); done
    what="$hogs busy loops"
fi
trap 'kill "${hog_pids[@]}" 2>/dev/null; wait 2>/dev/null' EXIT
echo "under_load: $what competing; $runs run(s) of: $*"
# The QEMU suites' results are make targets (a log per image run): removed before every run,
# so that each run runs the images again instead of finding them up to date.
fail=0
for t in "$@"; do
    for r in $(seq "$runs"); do
        rm -f build/arm/pil/*.log build/arm/pil/host_*.json build/stm32f405/test/*.log
        t0=$(date +%s)
        if make --no-print-directory "$t" >"$logs/$t.$r.log" 2>&1 </dev/null; then res=passed; else res=FAILED; fail=1; fi
        echo "under_load: make $t run $r/$runs: $res in $(($(date +%s) - t0)) s (load $(cut -d' ' -f1 /proc/loadavg); log $logs/$t.$r.log)"
    done
done
exit $fail
