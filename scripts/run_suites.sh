#!/usr/bin/env bash
# Runs test suites (make targets) JOBS at a time, each with its output in
# build/test-logs/SUITE.log. A suite's log is printed whole when it ends (so the
# output of parallel suites never interleaves), with its status and time; a
# table of all of them closes the run, and the exit status is 1 if any failed.
#
#   scripts/run_suites.sh JOBS SUITE...
#
# Used by `make test` (after one parallel build of everything the suites need).
set -uo pipefail
jobs=$1
shift
logs=${SUITE_LOGS:-build/test-logs}
mkdir -p "$logs"
make_cmd=${MAKE:-make}

declare -A pid_of start_of status_of time_of
queue=("$@")
running=()
t_all=$(date +%s)

finish() { # finish SUITE RC
    local s=$1 rc=$2 dt
    dt=$(($(date +%s) - start_of[$s]))
    time_of[$s]=$dt
    if [ "$rc" = 0 ]; then status_of[$s]=passed; else status_of[$s]="FAILED (exit $rc)"; fi
    echo "################ make $s: ${status_of[$s]} in ${dt} s (log: $logs/$s.log)"
    cat "$logs/$s.log"
    echo "################ end of make $s: ${status_of[$s]}"
}

while [ ${#queue[@]} -gt 0 ] || [ ${#running[@]} -gt 0 ]; do
    while [ ${#queue[@]} -gt 0 ] && [ ${#running[@]} -lt "$jobs" ]; do
        s=${queue[0]}
        queue=("${queue[@]:1}")
        start_of[$s]=$(date +%s)
        echo "################ make $s: started"
        $make_cmd --no-print-directory "$s" >"$logs/$s.log" 2>&1 </dev/null &
        pid_of[$s]=$!
        running+=("$s")
    done
    # wait for one suite to end (bash >= 5.1: -p names the process that ended)
    done_pid=""
    wait -n -p done_pid
    rc=$?
    still=()
    for s in "${running[@]}"; do
        if [ "${pid_of[$s]}" = "$done_pid" ]; then finish "$s" "$rc"; else still+=("$s"); fi
    done
    running=("${still[@]+"${still[@]}"}")
done

echo
echo "suite                 result             seconds"
pass=0
fail=0
for s in "$@"; do
    printf '%-21s %-18s %7s\n' "$s" "${status_of[$s]}" "${time_of[$s]}"
    if [ "${status_of[$s]}" = passed ]; then pass=$((pass + 1)); else fail=$((fail + 1)); fi
done
echo "wall time of the suites: $(($(date +%s) - t_all)) s with $jobs at a time"
if [ "$fail" = 0 ]; then echo "ALL TEST SUITES PASSED"; else echo "SOME TEST SUITES FAILED"; fi
echo "suites: $pass passed, $fail failed"
[ "$fail" = 0 ]
