#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds everything with -Werror and runs every test (unit + pty integration).
# On a fresh Debian machine it installs the few packages it needs first.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}

need=()
[ -f /usr/include/cmocka.h ] || need+=(libcmocka-dev)
command -v cmake >/dev/null || need+=(cmake)
command -v cc >/dev/null || need+=(gcc)
command -v python3 >/dev/null || need+=(python3)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
  else
    echo "missing packages: ${need[*]} (install them: sudo apt-get install ${need[*]})" >&2
    exit 1
  fi
fi

cmake -S . -B "$BUILD" -DSB_WERROR=ON ${SB_CMAKE_ARGS:-}
cmake --build "$BUILD" -j"$(nproc)"
ctest --test-dir "$BUILD" --output-on-failure
