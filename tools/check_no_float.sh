#!/bin/sh
# SPDX-License-Identifier: MIT
# Prove that the portable core has no floating point (behaviour.md OD-5, KI-2;
# reference defect §12 #16).
#
# Usage: tools/check_no_float.sh BUILD_DIR [LIB_NAME ...]
#   BUILD_DIR  a cross build made with cmake/arm-none-eabi.cmake
#   LIB_NAME   static libraries to check (default: sb_core sb_config sb_proto)
#
# Finds lib<NAME>.a (or, failing that, the <NAME>.dir/*.o objects), disassembles
# every object with arm-none-eabi-objdump and fails on
#   - any VFP/FPU instruction (vadd, vmul, vldr, vmov to s/d registers, vcvt, ...)
#   - any reference to a soft-float helper (__aeabi_f*, __aeabi_d*,
#     __aeabi_[ilu]2[fd], __aeabi_ul2[fd], __addsf3, __adddf3, __floatsidf, ...)
# Prints "PASS: N objects" on success; exit status 1 on a finding, 2 on usage or
# missing input.
set -eu

OBJDUMP=${OBJDUMP:-arm-none-eabi-objdump}

if [ $# -lt 1 ]; then
    echo "usage: $0 BUILD_DIR [LIB_NAME ...]" >&2
    exit 2
fi
build=$1
build=$(cd "$build" && pwd)
shift
[ $# -gt 0 ] || set -- sb_core sb_config sb_proto
if [ ! -d "$build" ]; then
    echo "check_no_float: no such build directory: $build" >&2
    exit 2
fi
if ! command -v "$OBJDUMP" >/dev/null 2>&1; then
    echo "check_no_float: $OBJDUMP not found" >&2
    exit 2
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM

# Soft-float helpers of the ARM run-time ABI and of libgcc.
helpers='__aeabi_(f|d)[a-z0-9]+|__aeabi_(i|ui|l|ul)2(f|d)|__aeabi_(f|d)2[a-z0-9]+'
helpers="$helpers"'|__(add|sub|mul|div|neg)(s|d|t)f3|__(extend|trunc)[a-z]+f2'
helpers="$helpers"'|__fix(uns)?(s|d|t)f[a-z]i|__float(un)?[a-z]i(s|d|t)f'
helpers="$helpers"'|__(eq|ne|lt|le|gt|ge|un|cmp)(s|d|t)f2|__pow[isd]i?f?2'
# VFP / FPU mnemonics (Thumb-2 FP extension and MVE-free M profile).
vfp='v(add|sub|mul|nmul|div|neg|abs|sqrt|fma|fms|fnma|fnms|mla|mls|nmla|nmls)\.f'
vfp="$vfp"'|vcvt[a-z]*\.|vcmpe?\.f|vldr|vstr|vldm|vstm|vpush|vpop|vmrs|vmsr|vsel|vmaxnm|vminnm|vrint'
vfp="$vfp"'|vmov(\.f(32|64)|\.32)?[[:space:]]+[sd][0-9]|vmov[[:space:]]+[a-z0-9]+,[[:space:]]*[sd][0-9]'

n=0
fail=0
check_obj() {
    obj=$1
    label=$2
    n=$((n + 1))
    # Instructions and call relocations, tagged with the enclosing function.
    "$OBJDUMP" -dr --no-show-raw-insn "$obj" 2>/dev/null | awk -v re="$vfp" -v hre="$helpers" -v lab="$label" '
        /^[0-9a-f]+ <.*>:$/ { fn = $2; gsub(/[<>:]/, "", fn); next }
        /^[[:space:]]+[0-9a-f]+:[[:space:]]*R_ARM_/ {
            if (match($0, hre)) {
                printf "FAIL: %s: %s: calls soft-float helper %s\n", lab, fn, substr($0, RSTART, RLENGTH); bad = 1
            }
            next
        }
        /^[[:space:]]+[0-9a-f]+:/ {
            line = $0; sub(/^[[:space:]]+[0-9a-f]+:[[:space:]]*/, "", line)
            if (line ~ ("^(" re ")")) { printf "FAIL: %s: %s: VFP instruction: %s\n", lab, fn, line; bad = 1 }
        }
        END { exit bad ? 1 : 0 }' >&2 || fail=1
    # Any other reference (data relocations, undefined symbols).
    "$OBJDUMP" -t "$obj" 2>/dev/null | awk '$0 ~ /\*UND\*/ { print $NF }' | grep -Ex "$helpers" >"$tmp/h" || true
    if [ -s "$tmp/h" ]; then
        while read -r sym; do
            echo "FAIL: $label: undefined reference to soft-float helper $sym" >&2
        done <"$tmp/h"
        fail=1
    fi
}

for lib in "$@"; do
    archives=$(find "$build" -name "lib$lib.a" -type f | sort)
    if [ -n "$archives" ]; then
        for a in $archives; do
            dir="$tmp/x_$lib"
            rm -rf "$dir"
            mkdir -p "$dir"
            (cd "$dir" && ${AR:-arm-none-eabi-ar} x "$a")
            for o in "$dir"/*.o "$dir"/*.obj; do
                [ -f "$o" ] || continue
                check_obj "$o" "lib$lib.a($(basename "$o"))"
            done
        done
        continue
    fi
    objs=$(find "$build" -path "*/$lib.dir/*" \( -name '*.o' -o -name '*.obj' \) -type f | sort)
    if [ -z "$objs" ]; then
        echo "check_no_float: no lib$lib.a or $lib.dir objects under $build" >&2
        exit 2
    fi
    for o in $objs; do
        check_obj "$o" "$o"
    done
done

if [ "$n" -eq 0 ]; then
    echo "check_no_float: no objects found" >&2
    exit 2
fi
if [ "$fail" -ne 0 ]; then
    echo "check_no_float: FAIL: floating point found in $n objects checked" >&2
    exit 1
fi
echo "check_no_float: PASS: $n objects checked, no VFP instructions, no soft-float helpers"
