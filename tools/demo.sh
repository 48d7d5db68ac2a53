#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job: builds if needed, starts the simulated base on a pseudo-
# terminal and drives it with basectl through a short scripted session.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-demo}
# shellcheck source=tools/install-deps.sh
. tools/install-deps.sh
sb_install_deps
if [ ! -x "$BUILD/sim_host/slambase-sim" ] || [ ! -x "$BUILD/sim_host/basectl" ]; then
  cmake -S . -B "$BUILD" -DSB_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" -j"$(nproc)" --target slambase-sim basectl >/dev/null
fi
SIM="$BUILD/sim_host/slambase-sim"
CTL="$BUILD/sim_host/basectl"

out=$(mktemp)
"$SIM" >"$out" 2>/dev/null &
sim=$!
trap 'kill $sim 2>/dev/null; wait $sim 2>/dev/null; rm -f "$out"' EXIT
for _ in $(seq 50); do grep -q '^uart: ' "$out" && break; sleep 0.05; done
port=$(sed -n 's/^uart: //p' "$out")
[ -n "$port" ] || { echo "slambase-sim did not start" >&2; exit 1; }
echo "simulated base on $port"

run() { echo; echo "\$ basectl --port $port $*"; "$CTL" --port "$port" "$@"; }
run info
run status
run drive 0.2 0.5 --for 2
run odom
run motor
run health
echo
echo "demo finished"
