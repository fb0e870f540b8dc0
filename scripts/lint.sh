#!/usr/bin/env bash
# Static analysis of the C sources: cppcheck and clang-tidy, both number
# builds.  Zero findings is the bar; any suppression is justified inline.
set -u
cd "$(dirname "$0")/.."
# The sources of one number build, as the Makefile picks them (LIB_SRC_float,
# LIB_SRC_fixed): a *_fixed.c is the fixed build's only, a *_float.c the float build's.
srcs() {
    ls lib/assg/src/*.c host_sim/src/*.c 2>/dev/null | grep -v -- "^lib/assg/src/.*_$1\.c\$"
}
inc="-Ilib/assg/include -Ihost_sim/include"
fail=0
for def in "" "-DASSG_FIXED=1"; do
    if [ -n "$def" ]; then src=$(srcs float); else src=$(srcs fixed); fi
    echo "  cppcheck ${def:-(float build)}"
    cppcheck --quiet --std=c99 --enable=warning,style,performance,portability \
        --inline-suppr --error-exitcode=1 --suppress=missingIncludeSystem \
        $inc $def $src || fail=1
done
for def in "" "-DASSG_FIXED=1"; do
    if [ -n "$def" ]; then src=$(srcs float); else src=$(srcs fixed); fi
    echo "  clang-tidy ${def:-(float build)}"
    out=$(clang-tidy --quiet $src -- -std=c99 $inc $def 2>/dev/null)
    if [ -n "$out" ]; then
        echo "$out"
        fail=1
    fi
done
if [ $fail = 0 ]; then echo "  lint: 0 findings"; else echo "*** lint: findings above"; fi
exit $fail
