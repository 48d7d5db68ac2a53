#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# All quality gates in one command, as CI runs them (docs/quality.md):
#   lint      host build (-Werror) + tools/lint.sh (cppcheck, clang-tidy)
#   portable  tools/check_portable.sh: no heap/stdio/float in proto/ src/
#             include/, gcc and clang -Werror builds of the host tree
#   coverage  tools/coverage.sh: unit tests + fuzz replays, gcovr line >= 90 %,
#             branch >= 75 % over proto/ + src/
#   fuzz      clang -fsanitize=fuzzer,address,undefined build, every target
#             for SB_FUZZ_SECONDS (default 60) from the committed corpus and
#             the frames.tsv seeds; prints executions per target
#   fuzz-long (not in the default set) every target for SB_FUZZ_RUNS
#             executions (default 10^7, -runs=N), SB_FUZZ_JOBS at a time
#             (default 2) under nice -n 10; prints and records in
#             BUILD/fuzzing/fuzz-long.txt executions, exec/s, final cov/ft and
#             the corpus before/after per target
#   stack     tools/stack_usage.sh (Cortex-M4 worst case per task) and the
#             no-float proof of the same cross build (tools/check_no_float.sh)
# Usage: tools/gates.sh [GATE ...]    (default: all, in the order above)
# Env: SB_FUZZ_SECONDS  seconds per fuzz target (default 60)
#      SB_FUZZ_MERGE=1  merge new coverage-increasing fuzz inputs into
#                       tests/fuzz/corpus/<target>/ (then review and commit)
#      SB_FUZZ_JOBS     fuzz targets run in parallel (default: all at once;
#                       fuzz-long: 2)
#      SB_FUZZ_TARGETS  fuzz targets to run (default: frame msg app config)
#      SB_FUZZ_RUNS     fuzz-long: executions per target (default 10000000)
#      SB_FUZZ_MAX_SECONDS  fuzz-long: optional time cap per target; a target
#                       stopped by it is reported SHORT and the gate fails
# Every gate runs; the exit status is 1 when any failed.
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
JOBS=$(nproc 2>/dev/null || echo 2)
SECS=${SB_FUZZ_SECONDS:-60}
FUZZ_BUILD=${SB_FUZZ_BUILD:-build-fuzz}
TARGETS=${SB_FUZZ_TARGETS:-frame msg app config}

gate_lint() {
  cmake -S . -B build -DSB_WERROR=ON >/dev/null &&
    cmake --build build -j"$JOBS" >/dev/null &&
    ./tools/lint.sh build
}

gate_portable() {
  ./tools/check_portable.sh
}

gate_coverage() {
  ./tools/coverage.sh build-cov
}

gate_stack() {
  SB_STACK_LIMIT=${SB_STACK_LIMIT:-768} ./tools/stack_usage.sh build-stack && ./tools/check_no_float.sh build-stack sb_core sb_config sb_proto sb_app
}

fuzz_build() {
  command -v clang >/dev/null || { echo "fuzz: clang missing (apt-get install clang libclang-rt-14-dev)"; return 1; }
  cmake -S . -B "$FUZZ_BUILD" -DCMAKE_C_COMPILER=clang -DSB_FUZZ=ON \
        -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null || return 1
  # shellcheck disable=SC2046
  $1 cmake --build "$FUZZ_BUILD" -j"$JOBS" --target fuzz_seeds $(for t in $TARGETS; do echo "fuzz_$t"; done) \
        >"$FUZZ_BUILD/.fuzz_build.log" 2>&1 ||
    { grep error "$FUZZ_BUILD/.fuzz_build.log" | head -n 30; return 1; }
}

# Crash inputs in hex (fuzz and fuzz-long).
fuzz_artifacts() {
  local fdir=$1 a
  for a in "$fdir/artifacts/"*; do
    [ -f "$a" ] || continue
    echo "--- $a (add it to tests/fuzz/corpus/<target>/ as a regression input once fixed):"
    od -An -tx1 -v "$a" | tr -s ' \n' ' ' | cut -c1-600; echo
    grep -hE 'fuzz invariant failed|ERROR: |SUMMARY' "$fdir"/*.log | head -n 5
  done
}

gate_fuzz() {
  fuzz_build || return 1
  local fdir="$ROOT/$FUZZ_BUILD/fuzzing"
  mkdir -p "$fdir"
  local pids=()
  for t in $TARGETS; do
    # (targets without frames.tsv seeds, e.g. config, get an empty folder)
    mkdir -p "$fdir/corpus-$t" "$fdir/artifacts" "$ROOT/$FUZZ_BUILD/tests/fuzz/seeds/$t"
    rm -f "$fdir/artifacts/$t-"*
    (cd "$fdir" && exec "$ROOT/$FUZZ_BUILD/tests/fuzz/fuzz_$t" -max_total_time="$SECS" \
        -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
        -artifact_prefix="$fdir/artifacts/$t-" "$fdir/corpus-$t" \
        "$ROOT/tests/fuzz/corpus/$t" "$ROOT/$FUZZ_BUILD/tests/fuzz/seeds/$t" \
        >"$fdir/$t.log" 2>&1) &
    pids+=($!)
    if [ -n "${SB_FUZZ_JOBS:-}" ] && [ "${#pids[@]}" -ge "$SB_FUZZ_JOBS" ]; then
      wait "${pids[0]}"; pids=("${pids[@]:1}")
    fi
  done
  wait
  local bad=0
  printf '%-8s %14s %8s  %s\n' target executions exec/s result
  for t in $TARGETS; do
    local log="$fdir/$t.log" runs rate res
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    rate=$(( ${runs:-0} / (SECS > 0 ? SECS : 1) ))
    res=ok
    if [ -z "$runs" ]; then
      res="DID NOT RUN (log: $log)"
      bad=1
    elif ls "$fdir/artifacts/$t-"* >/dev/null 2>&1 || grep -qE '^==[0-9]+==ERROR|fuzz invariant failed|SUMMARY:' "$log"; then
      res="CRASH (log: $log)"
      bad=1
    fi
    printf '%-8s %14s %8s  %s\n' "$t" "${runs:-?}" "$rate" "$res"
  done
  fuzz_artifacts "$fdir"
  if [ "${SB_FUZZ_MERGE:-0}" = 1 ]; then
    for t in $TARGETS; do
      "$ROOT/$FUZZ_BUILD/tests/fuzz/fuzz_$t" -merge=1 "$ROOT/tests/fuzz/corpus/$t" "$fdir/corpus-$t" \
        >"$fdir/$t.merge.log" 2>&1 && echo "merged into tests/fuzz/corpus/$t: $(grep -o 'added [0-9]* new units' "$fdir/$t.merge.log")"
    done
  fi
  return $bad
}

# One target of fuzz-long: a fresh working corpus, the committed corpus and
# the seeds as inputs; libFuzzer writes new inputs into the working corpus.
fuzz_long_one() {
  local t=$1 fdir=$2 runs=$3 cap=()
  [ -n "${SB_FUZZ_MAX_SECONDS:-}" ] && cap=(-max_total_time="$SB_FUZZ_MAX_SECONDS")
  rm -rf "$fdir/long-corpus-$t"
  mkdir -p "$fdir/long-corpus-$t" "$fdir/artifacts" "$ROOT/$FUZZ_BUILD/tests/fuzz/seeds/$t"
  rm -f "$fdir/artifacts/long-$t-"*
  date +%s >"$fdir/long-$t.time"
  (cd "$fdir" && exec nice -n 10 "$ROOT/$FUZZ_BUILD/tests/fuzz/fuzz_$t" -runs="$runs" "${cap[@]}" \
      -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="$fdir/artifacts/long-$t-" "$fdir/long-corpus-$t" \
      "$ROOT/tests/fuzz/corpus/$t" "$ROOT/$FUZZ_BUILD/tests/fuzz/seeds/$t" \
      >"$fdir/long-$t.log" 2>&1)
  date +%s >>"$fdir/long-$t.time"
}

gate_fuzz-long() {
  local runs=${SB_FUZZ_RUNS:-10000000} jobs=${SB_FUZZ_JOBS:-2}
  fuzz_build "nice -n 10" || return 1
  local fdir="$ROOT/$FUZZ_BUILD/fuzzing"
  mkdir -p "$fdir"
  local pids=() t
  for t in $TARGETS; do
    fuzz_long_one "$t" "$fdir" "$runs" &
    pids+=($!)
    if [ "${#pids[@]}" -ge "$jobs" ]; then
      wait "${pids[0]}"; pids=("${pids[@]:1}")
    fi
  done
  wait
  local bad=0 out="$fdir/fuzz-long.txt"
  {
    echo "fuzz-long $(date -u +%Y-%m-%dT%H:%MZ) $(git rev-parse --short HEAD 2>/dev/null) runs=$runs jobs=$jobs${SB_FUZZ_MAX_SECONDS:+ cap=${SB_FUZZ_MAX_SECONDS}s}"
    printf '%-7s %11s %7s %7s %6s %6s %13s %9s  %s\n' target executions secs exec/s cov ft corpus-before corpus-new result
    for t in $TARGETS; do
      local log="$fdir/long-$t.log" n rate secs cov ft before after fresh res
      n=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
      rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
      secs=$(( $(tail -n 1 "$fdir/long-$t.time") - $(head -n 1 "$fdir/long-$t.time") ))
      rate=$(( ${n:-0} / (secs > 0 ? secs : 1) ))
      # libFuzzer's INITED line: the loaded corpus (inputs that add
      # features); DONE: the corpus at the end, with cov/ft
      before=$(sed -n 's/.*INITED.* corp: \([0-9]*\)\/.*/\1/p' "$log" | head -n 1)
      after=$(sed -n 's/.*DONE.* corp: \([0-9]*\)\/.*/\1/p' "$log" | tail -n 1)
      cov=$(sed -n 's/.*DONE *cov: \([0-9]*\) .*/\1/p' "$log" | tail -n 1)
      ft=$(sed -n 's/.*DONE.* ft: \([0-9]*\) .*/\1/p' "$log" | tail -n 1)
      fresh=$(find "$fdir/long-corpus-$t" -type f | wc -l)
      res=ok
      if [ -z "$n" ]; then
        res="DID NOT RUN (log: $log)"; bad=1
      elif ls "$fdir/artifacts/long-$t-"* >/dev/null 2>&1 || grep -qE '^==[0-9]+==ERROR|fuzz invariant failed|SUMMARY:' "$log"; then
        res="CRASH (log: $log)"; bad=1
      elif [ "$n" -lt "$runs" ]; then
        res="SHORT: $n of $runs (time cap)"; bad=1
      fi
      printf '%-7s %11s %7s %7s %6s %6s %13s %9s  %s\n' "$t" "${n:-?}" "$secs" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
        "${before:-?}" "${after:-?}/+$fresh" "$res"
    done
  } >"$out.new" # (no pipe: bad must stay in this shell)
  cat "$out.new" && cat "$out.new" >>"$out" && rm -f "$out.new"
  echo "(corpus-new: libFuzzer's corpus at the end / new input files written; appended to $out)"
  fuzz_artifacts "$fdir"
  return $bad
}

gates=("$@")
[ ${#gates[@]} -gt 0 ] || gates=(lint portable coverage fuzz stack)
declare -A result
fail=0
for g in "${gates[@]}"; do
  if ! declare -F "gate_$g" >/dev/null; then
    echo "unknown gate: $g (lint portable coverage fuzz fuzz-long stack)" >&2
    exit 2
  fi
  echo "==== gate: $g"
  start=$(date +%s)
  if "gate_$g"; then result[$g]=PASS; else result[$g]=FAIL; fail=1; fi
  echo "==== gate: $g: ${result[$g]} ($(( $(date +%s) - start )) s)"
done
echo "==== summary"
for g in "${gates[@]}"; do printf '  %-9s %s\n' "$g" "${result[$g]}"; done
exit $fail
