#!/usr/bin/env bash
# The layers of the build (Makefile: LIB_INC, SIM_INC; mk/firmware.mk: FW_APP_INC), proved
# by probes: each component's include paths compile a probe that includes a header the
# component may use, and refuse one that includes a header of a layer it may not see.
# Run by `make check-layers` (part of `make lint`), which passes the flags:
#   CC, LIB_INC (lib/assg), SIM_INC (host_sim/src), FW_APP_INC (firmware/app).
set -u
: "${CC:=gcc}" "${LIB_INC:?}" "${SIM_INC:?}" "${FW_APP_INC:?}"

fail=0
# probe LABEL EXPECT FLAGS HEADER: compile '#include "HEADER"' with FLAGS; EXPECT ok|refused
probe() {
    local label=$1 expect=$2 flags=$3 header=$4 got
    # shellcheck disable=SC2086  # FLAGS is a list of options
    if printf '#include "%s"\nint layer_probe;\n' "$header" |
        $CC -std=c99 -fsyntax-only $flags -x c - >/dev/null 2>&1; then
        got=ok
    else
        got=refused
    fi
    if [ "$got" != "$expect" ]; then
        echo "*** check-layers: $label including \"$header\": $got, expected $expect"
        fail=1
    fi
}

# lib/assg sees only its own headers
probe lib ok "$LIB_INC" assg/assg.h
probe lib refused "$LIB_INC" sim/eha_plant.h
probe lib refused "$LIB_INC" hal.h
probe lib refused "$LIB_INC" ecu_app.h
# the plant (host_sim/src) sees the library and its own headers, not the firmware
probe host_sim ok "$SIM_INC" sim/eha_plant.h
probe host_sim ok "$SIM_INC" assg/scalar.h
probe host_sim refused "$SIM_INC" hal.h
probe host_sim refused "$SIM_INC" ecu_app.h
# firmware/app sees the library, hal.h, its own headers, the codec and the generated defaults
probe firmware/app ok "$FW_APP_INC" ecu_app.h
probe firmware/app ok "$FW_APP_INC" assg_can.h
probe firmware/app ok "$FW_APP_INC" ecu_param_defaults.h
probe firmware/app refused "$FW_APP_INC" sim/eha_plant.h
probe firmware/app refused "$FW_APP_INC" ecu_sim.h
probe firmware/app refused "$FW_APP_INC" ecu_replay.h
probe firmware/app refused "$FW_APP_INC" can_port.h

if [ "$fail" = 0 ]; then
    echo "  check-layers: lib, host_sim and firmware/app compile with their own include paths only (15 probes)"
fi
exit "$fail"
