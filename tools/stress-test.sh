#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the README's test command (./tools/test-all.sh) N times (default 5)
# while stress-ng keeps both cores busy (--cpu 2, Debian package
# stress-ng), and ends with the line "N passed, M failed" counting runs.
# Every timing bound in the tests must hold on a loaded machine
# (docs/quality.md "Dependable under load"); a run that fails keeps its
# log in build/stress/run-K.log and its failing tests are listed.
#   tools/stress-test.sh [N]
# Env: SB_STRESS_CPU (stressor count, default 2), and whatever test-all.sh
# reads (BUILD, SB_REQUIRE_QEMU, ...).
set -uo pipefail
cd "$(dirname "$0")/.."
n=${1:-5}
case "$n" in
'' | *[!0-9]*) echo "usage: tools/stress-test.sh [N]  (N runs, default 5)" >&2; exit 2 ;;
esac
if ! command -v stress-ng >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq stress-ng >/dev/null
  fi
  command -v stress-ng >/dev/null ||
    { echo "stress-test: stress-ng missing (sudo apt-get install stress-ng)" >&2; exit 2; }
fi
logdir=${BUILD:-build}/stress
mkdir -p "$logdir"

stress_pid=
stop_stress() {
  if [ -n "$stress_pid" ]; then
    kill "$stress_pid" 2>/dev/null
    wait "$stress_pid" 2>/dev/null
    stress_pid=
  fi
}
trap stop_stress EXIT INT TERM

pass=0 fail=0
for k in $(seq 1 "$n"); do
  # a fresh stressor per run, bounded in time even if this script is killed
  stress-ng --cpu "${SB_STRESS_CPU:-2}" --timeout 3600s --quiet &
  stress_pid=$!
  log="$logdir/run-$k.log"
  t0=$(date +%s)
  if ./tools/test-all.sh >"$log" 2>&1; then
    pass=$((pass + 1))
    res=passed
  else
    fail=$((fail + 1))
    res=FAILED
  fi
  stop_stress
  summary=$(grep -E '^[0-9]+% tests passed' "$log" | tail -n 1)
  echo "stress run $k/$n: $res in $(($(date +%s) - t0)) s under stress-ng --cpu ${SB_STRESS_CPU:-2}: ${summary:-no ctest summary}"
  if [ "$res" = FAILED ]; then
    sed -n '/The following tests FAILED/,$p' "$log" | head -n 30
    echo "  (full log: $log)"
  fi
done
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
