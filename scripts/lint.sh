#!/usr/bin/env bash
# Static analysis of all C and Python of the project: cppcheck and clang-tidy on
# every C component, with the include paths and defines of its Makefile rule, in
# both number builds; ruff (pinned in requirements.txt) on every *.py in git.
# Zero findings is the bar; any suppression is justified inline.
#
#   scripts/lint.sh            everything, LINT_JOBS (2) tools at a time
#   scripts/lint.sh --list     the jobs it would run, one a line (tool|label|flags|files)
#
# Variables: BUILD (build), LINT_JOBS (2), RUFF (.venv/bin/ruff), CPPCHECK, CLANG_TIDY, CLANG.
#
# The two Cortex-M ports are analysed for the target they are built for (clang's
# arm-none-eabi triple with newlib's headers, -mcpu as mk/firmware.mk): their
# register accesses, inline assembly and __ARM_* branches are those of the images,
# which a host analysis (-DSTM32_REG_MODEL=1, the tests' register model) would not see.
set -u
cd "$(dirname "$0")/.."

BUILD=${BUILD:-build}
LINT_JOBS=${LINT_JOBS:-2}
RUFF=${RUFF:-.venv/bin/ruff}
CPPCHECK=${CPPCHECK:-cppcheck}
CLANG_TIDY=${CLANG_TIDY:-clang-tidy}
CLANG=${CLANG:-clang}

# ---- one job: "tool|label|flags|files" -> its findings on stdout ---------------
if [ "${1:-}" = "--job" ]; then
    IFS='|' read -r tool label flags files <<<"$2"
    log=$(mktemp -p "$LINT_OUT")
    # shellcheck disable=SC2086  # flags and files are word lists
    {
    case $tool in
    cppcheck)
        $CPPCHECK --quiet --std=c99 --enable=warning,style,performance,portability \
            --inline-suppr --error-exitcode=1 --suppress=missingIncludeSystem \
            $flags $files 2>&1 ;;
    clang-tidy|clang-tidy-fixed)
        # the fixed build of a file whose preprocessed source is the float build's is not analysed twice
        if [ "$tool" = clang-tidy-fixed ] &&
           [ "$($CLANG -E -P -std=c99 $flags $files 2>&1 | md5sum)" = \
             "$($CLANG -E -P -std=c99 ${flags/-DASSG_FIXED=1/} $files 2>&1 | md5sum)" ]; then
            :
        else
            # clang-tidy prints its findings on stdout, the counts of suppressed warnings on stderr
            $CLANG_TIDY --quiet $files -- -std=c99 $flags 2>/dev/null
        fi ;;
    ruff)
        $RUFF check --quiet --no-cache $files 2>&1 ;;
    esac
    rc=$?
    [ $rc = 0 ] || echo "  ($tool $label: exit $rc)"
    } > "$log"
    exit 0
fi

# ---- the generated headers the firmware includes ---------------------------------
make --no-print-directory -s BUILD="$BUILD" "$BUILD/fw-gen/ecu_param_defaults.h" "$BUILD/fw-gen/ctl_schema.h" >/dev/null || exit 1

# ---- components: label|target|flags|files ---------------------------------------
# flags: the include paths and defines of the component's Makefile rule; target: the
# compiler's target options, for clang-tidy only (cppcheck needs no target).
# by layer, as the Makefile's LIB_INC, SIM_INC (INC) and mk/firmware.mk's FW_APP_INC, FW_ARM_INC
LIB_INC="-Ilib/assg/include"
INC="$LIB_INC -Ihost_sim/include"
FW_INC="-Ifirmware/hal -Ifirmware/app -Ifirmware/can/gen -I$BUILD/fw-gen"
FW_APP_INC="$LIB_INC $FW_INC"
FW_ARM_INC="$FW_APP_INC -Ifirmware/port/common -Ihost_sim/include"
ARM_SYS="--target=arm-none-eabi --sysroot=/usr/lib/arm-none-eabi -mthumb"
ARM_M4="$ARM_SYS -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16"
ARM_M0="$ARM_SYS -mcpu=cortex-m0plus"
MPS2=firmware/port/mps2_an386
ST=firmware/port/stm32f405
gitc() { git ls-files "$@" | tr '\n' ' '; }
# the library's sources of one number build, as the Makefile picks them (LIB_SRC_float,
# LIB_SRC_fixed): a *_fixed.c is the fixed build's only, a *_float.c the float build's
lib_src() { git ls-files 'lib/assg/src/*.c' | grep -v -- "_$1\.c\$" | tr '\n' ' '; }

# the library (Makefile: VARIANT_RULES), each build with its own files
LIB_FLOAT=("lib||$LIB_INC|$(lib_src fixed)")
LIB_FIXED=("lib||$LIB_INC|$(lib_src float)")
COMPONENTS=(
    # the plant (Makefile: SIM_INC)
    "plant||$INC|$(gitc 'host_sim/src/*.c')"
    # the SIL, the plant tool and the drivers the Python tests run (mk/sim.mk, sil.mk, model.mk, bench.mk)
    "host_sim||-D_POSIX_C_SOURCE=200809L $INC -Ihost_sim/sil $FW_INC -Itests/support|$(gitc 'host_sim/sil/*.c' 'host_sim/tools/*.c' 'tests/tools/*.c' 'tests/bench/*.c')"
    # the application and the CAN codec (mk/firmware.mk: FW_APP_INC)
    "app||$FW_APP_INC|$(gitc 'firmware/app/*.c' 'firmware/can/gen/*.c')"
    # the common port code and the Linux port (mk/firmware.mk: FW_LNX_CFL)
    "firmware-linux||-D_POSIX_C_SOURCE=200809L $INC -Ihost_sim/sil $FW_INC -Ifirmware/port/common -Ifirmware/port/linux|$(gitc 'firmware/port/common/*.c' 'firmware/port/linux/*.c')"
    # the MPS2-AN386 port for the Cortex-M4F (mk/firmware.mk: FW_CFL_m4-*, FW_ARM_INC)
    "mps2-m4|$ARM_M4|-DECU_PARAM_NAMES=0 $FW_ARM_INC -I$MPS2|$(gitc "$MPS2/*.c")"
    # the STM32F405 port (mk/stm32.mk: ST_INC); main_stm32.c once more as the boot image
    "stm32|$ARM_M4|-DECU_PARAM_NAMES=0 $FW_ARM_INC -I$ST -I$MPS2|$(gitc "$ST/*.c")"
    "stm32-boot|$ARM_M4|-DECU_PARAM_NAMES=0 -DSTM32_BOOT_TICKS=2000 $FW_ARM_INC -I$ST -I$MPS2|$ST/main_stm32.c"
    # the libFuzzer target of the INI reader (mk/can.mk: FUZZ_INI_CFL)
    "fuzz-ini||-D_POSIX_C_SOURCE=200809L $INC -Ihost_sim/sil $FW_INC|tests/fuzz/fuzz_ini.c"
    # the controller libFuzzer targets (mk/can.mk: FUZZ_LIB_CFL), with the agreement check of the fixed PID
    "fuzz-ctl||$INC -Itests/support -Itests/fuzz -DFUZZ_CTL=FZ_PID|tests/fuzz/fuzz_ctl.c tests/fuzz/fuzz_ctl_api.c"
)
FIXED_ONLY=(
    # the M0+ images are fixed-point only (FW_CFL_m0-fixed): the bench's __ARM_ARCH_6M__ branch
    "mps2-m0|$ARM_M0|-DECU_PARAM_NAMES=0 $FW_ARM_INC -I$MPS2|$MPS2/pil_bench.c"
    # the libFuzzer target (mk/can.mk: FUZZ_CFL)
    "fuzz||$INC $FW_INC|tests/fuzz/fuzz_proto.c tests/fuzz/fuzz_xcp.c"
)

jobs=()
add_jobs() { # add_jobs 'number build define' clang-tidy|clang-tidy-fixed component...
    local def=$1 tidy=$2 c label target flags files f
    shift 2
    for c in "$@"; do
        IFS='|' read -r label target flags files <<<"$c"
        label="$label $([ -n "$def" ] && echo fixed || echo float)"
        # cppcheck: without -DASSG_FIXED it checks every configuration of the #ifs
        jobs+=("cppcheck|$label|$flags $def|$files")
        for f in $files; do jobs+=("$tidy|$label|$target $flags $def|$f"); done
    done
}
add_jobs "" clang-tidy "${LIB_FLOAT[@]}" "${COMPONENTS[@]}"
add_jobs "-DASSG_FIXED=1" clang-tidy "${LIB_FIXED[@]}"
add_jobs "-DASSG_FIXED=1" clang-tidy-fixed "${COMPONENTS[@]}"
add_jobs "-DASSG_FIXED=1" clang-tidy "${FIXED_ONLY[@]}"
jobs+=("ruff|python||$(gitc '*.py')")
if [ "${1:-}" = "--list" ]; then printf '%s\n' "${jobs[@]}"; exit 0; fi

echo "  lint: cppcheck and clang-tidy on $(( 1 + ${#COMPONENTS[@]} + ${#FIXED_ONLY[@]} )) C components (float, fixed), ruff on the Python; ${#jobs[@]} jobs, $LINT_JOBS at a time"
[ -x "$RUFF" ] || { echo "*** lint: $RUFF missing (make deps installs requirements.txt into .venv)"; exit 1; }
LINT_OUT=$(mktemp -d)
export LINT_OUT CPPCHECK CLANG_TIDY CLANG RUFF
trap 'rm -rf "$LINT_OUT"' EXIT
printf '%s\0' "${jobs[@]}" | xargs -0 -n 1 -P "$LINT_JOBS" "$0" --job
out=$(cat "$LINT_OUT"/*)
if [ -z "$out" ]; then echo "  lint: 0 findings"; exit 0; fi
echo "$out"
echo "*** lint: findings above"
exit 1
