#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Portability gate (docs/quality.md):
#  1. source scan: proto/ src/ include/ (the portable libraries and their
#     headers) must not use the heap (malloc calloc realloc free aligned_alloc),
#     stdio (stdio.h printf fprintf sprintf snprintf vprintf puts fputs putchar
#     FILE fopen ...), or floating point (float/double/long double keywords,
#     math.h/float.h/complex.h/fenv.h, float literals such as 1.0 .5 1e3 2.f
#     0x1p3). Comments, string and character literals are ignored.
#  2. a gcc and a clang build of the whole host tree with -Werror.
# Usage: tools/check_portable.sh [--scan-only] [DIR ...]   (default: proto src include)
# Env: SB_GCC_BUILD (default build-gcc-werror), SB_CLANG_BUILD (default build-clang)
# Exit 1 on a finding or a failed build.
set -euo pipefail
cd "$(dirname "$0")/.."

scan_only=0
if [ "${1:-}" = "--scan-only" ]; then
  scan_only=1
  shift
fi
[ $# -gt 0 ] || set -- proto src include

files=$(find "$@" -type f \( -name '*.c' -o -name '*.h' \) | sort)
if [ -z "$files" ]; then
  echo "check_portable: no sources under $*" >&2
  exit 2
fi

# Strip comments, string and character literals, keeping line numbers.
strip_c() {
  python3 - "$1" <<'PY'
import re, sys
src = open(sys.argv[1], encoding="utf-8", errors="replace").read()
out, i, n = [], 0, len(src)
while i < n:
    c = src[i]
    if src.startswith("//", i):
        j = src.find("\n", i)
        j = n if j < 0 else j
        i = j
    elif src.startswith("/*", i):
        j = src.find("*/", i + 2)
        j = n if j < 0 else j + 2
        out.append("\n" * src.count("\n", i, j) or " ")
        i = j
    elif c in "\"'":
        j = i + 1
        while j < n and src[j] != c and src[j] != "\n":
            j += 2 if src[j] == "\\" else 1
        # keep the include path of #include "..." (never a finding anyway)
        out.append(c + c)
        i = j + 1
    else:
        out.append(c)
        i += 1
sys.stdout.write("".join(out))
PY
}

heap='\b(malloc|calloc|realloc|free|aligned_alloc|reallocarray|strdup|strndup)[[:space:]]*\('
stdio='\b(printf|fprintf|sprintf|snprintf|vprintf|vfprintf|vsprintf|vsnprintf|puts|fputs|putchar|putc|fputc|getchar|fgets|scanf|sscanf|fscanf|fopen|fclose|fread|fwrite|fflush|perror|FILE|stdout|stderr|stdin)\b'
stdio_h='#[[:space:]]*include[[:space:]]*<(stdio\.h|cstdio)>'
float_kw='\b(float|double|_Float[0-9]+|_Complex|float_t|double_t)\b'
float_h='#[[:space:]]*include[[:space:]]*<(math\.h|float\.h|complex\.h|fenv\.h|tgmath\.h)>'
# decimal with a dot (1. 1.5 .5), exponent (1e3), hex float (0x1p3), f suffix on a
# dotted/exponent literal; not hex integers (0x1E5), not identifiers (a.b).
float_lit='(^|[^[:alnum:]_.])([0-9]+\.[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?[fFlL]?\b|(^|[^[:alnum:]_.])[0-9]+[eE][+-]?[0-9]+[fFlL]?\b|(^|[^[:alnum:]_.])0[xX][0-9a-fA-F]*\.?[0-9a-fA-F]*[pP][+-]?[0-9]+'

fail=0
report() { # rule file
  local rule=$1 f=$2 re=$3
  local hits
  hits=$(strip_c "$f" | grep -nE "$re" || true)
  if [ -n "$hits" ]; then
    while IFS= read -r h; do
      echo "FAIL: $f:${h%%:*}: $rule: ${h#*:}" >&2
    done <<<"$hits"
    fail=1
  fi
}
count=0
for f in $files; do
  count=$((count + 1))
  report "heap" "$f" "$heap"
  report "stdio" "$f" "$stdio"
  report "stdio" "$f" "$stdio_h"
  report "floating point" "$f" "$float_kw"
  report "floating point" "$f" "$float_h"
  # #include lines and the preprocessor's version tests are not float literals
  hits=$(strip_c "$f" | grep -nE "$float_lit" | grep -vE '^[0-9]+:[[:space:]]*#[[:space:]]*(include|line)' || true)
  if [ -n "$hits" ]; then
    while IFS= read -r h; do
      echo "FAIL: $f:${h%%:*}: float literal: ${h#*:}" >&2
    done <<<"$hits"
    fail=1
  fi
done
if [ "$fail" -ne 0 ]; then
  echo "check_portable: FAIL: heap, stdio or floating point in portable code (see above)" >&2
  exit 1
fi
echo "check_portable: scan PASS: $count files in $*: no heap, no stdio, no floating point"
[ "$scan_only" -eq 1 ] && exit 0

jobs=$(nproc 2>/dev/null || echo 2)
GCC_BUILD=${SB_GCC_BUILD:-build-gcc-werror}
CLANG_BUILD=${SB_CLANG_BUILD:-build-clang}
echo "== gcc -Werror build of the host tree ($GCC_BUILD)"
build() { # dir compiler
  local log="$1/.sb_build.log"
  mkdir -p "$1"
  if ! { cmake -S . -B "$1" -DCMAKE_C_COMPILER="$2" -DSB_WERROR=ON &&
         cmake --build "$1" -j"$jobs"; } >"$log" 2>&1; then
    grep -E 'error|Error' "$log" | head -n 40 >&2
    echo "check_portable: FAIL: $2 -Werror build (full log: $log)" >&2
    exit 1
  fi
}
build "$GCC_BUILD" gcc
echo "== clang -Werror build of the host tree ($CLANG_BUILD)"
build "$CLANG_BUILD" clang
echo "check_portable: PASS: scan clean, gcc and clang -Werror builds clean"
