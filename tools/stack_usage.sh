#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Worst-case stack per task of the firmware (docs/quality.md).
# Cross-builds sb_proto, sb_config, sb_core and sb_app for the Cortex-M4
# (cmake/arm-none-eabi.cmake) with -fstack-usage -fcallgraph-info=su, reads
# every .ci call graph (nodes carry gcc's per-function frame size, edges the
# direct calls) and prints, for each task, the deepest call chain and its
# stack in bytes: app_step (one main-loop pass) and its tasks core_service
# (-> dispatch_frame -> ...), core_tick, core_health_eval, plus app_init.
# Calls into code outside these libraries (HAL backend, libc: memcpy,
# memset, ...) count 0 bytes and are listed; indirect calls and recursion are
# reported (recursion makes the figure unbounded and fails the script, unless
# it is a reviewed, depth-bounded self-recursion listed in
# SB_STACK_RECURSION="name=max_depth,..."; empty by default: the
# GET_BINARY_CONF blob walker in src/config_validate.c is iterative).
# Usage: tools/stack_usage.sh [BUILD_DIR]     (default build-stack)
# Env:   SB_STACK_LIMIT=bytes  fail when the maximum exceeds it.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-stack}
command -v arm-none-eabi-gcc >/dev/null || { echo "stack_usage: arm-none-eabi-gcc missing" >&2; exit 2; }

mkdir -p "$BUILD"
if ! { cmake -S . -B "$BUILD" -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
         -DCMAKE_BUILD_TYPE=MinSizeRel \
         -DCMAKE_C_FLAGS_MINSIZEREL="-Os -DNDEBUG -fstack-usage -fcallgraph-info=su" &&
       cmake --build "$BUILD" -j"$(nproc)" --target sb_proto sb_config sb_core sb_app; } >"$BUILD/.stack_build.log" 2>&1; then
  grep -E 'error' "$BUILD/.stack_build.log" | head -n 40 >&2
  echo "stack_usage: cross build failed (log: $BUILD/.stack_build.log)" >&2
  exit 1
fi

python3 - "$BUILD" "${SB_STACK_LIMIT:-0}" "${SB_STACK_RECURSION-}" <<'PY'
import glob, os, re, sys
build, limit = sys.argv[1], int(sys.argv[2])
# Reviewed, depth-bounded self-recursion: name=max depth (frames on the stack).
bounded = dict((k, int(v)) for k, v in (x.split("=") for x in sys.argv[3].split(",") if x))
libs = ("sb_proto.dir", "sb_config.dir", "sb_core.dir", "sb_app.dir")
cis = [p for p in glob.glob(os.path.join(build, "**", "*.ci"), recursive=True)
       if any(l in p for l in libs)]
if not cis:
    sys.exit("stack_usage: no .ci files (gcc without -fcallgraph-info?)")
node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
size = {}      # title -> (bytes, qualifier)
where = {}
edges = {}
for ci in cis:
    for line in open(ci, encoding="utf-8", errors="replace"):
        m = node_re.search(line)
        if m:
            title, label = m.groups()
            parts = label.split("\\n")
            s = re.search(r"(\d+) bytes \(([^)]*)\)", label)
            if s:
                size[title] = (int(s.group(1)), s.group(2))
                where[title] = parts[1] if len(parts) > 1 else ""
            continue
        m = edge_re.search(line)
        if m:
            edges.setdefault(m.group(1), []).append(m.group(2))

def short(t):
    return t.rsplit(":", 1)[-1] if "/" in t else t

external, indirect, dynamic, recursive, bounded_used = set(), set(), set(), set(), set()
memo = {}

def worst(t, stack):
    if t in memo:
        return memo[t]
    if t == "__indirect_call":
        indirect.add(stack[-1] if stack else "?")
        return (0, [])
    if t not in size:
        external.add(t)
        return (0, [])
    if t in stack:
        recursive.add(" -> ".join(short(s) for s in stack + [t]))
        return (0, [])
    own, qual = size[t]
    if qual != "static":
        dynamic.add(f"{short(t)} ({qual})")
    best = (0, [])
    depth = bounded.get(short(t), 1)
    if depth > 1:
        own *= depth
        bounded_used.add(f"{short(t)} x{depth}")
    for c in sorted(set(edges.get(t, []))):
        if c == t and depth > 1:
            continue
        r = worst(c, stack + [t])
        if r[0] > best[0]:
            best = r
    res = (own + best[0], [t] + best[1])
    memo[t] = res
    return res

tasks = [("app_init", "start-up"), ("app_step", "one main-loop pass (all tasks)"),
         ("core_service", "link task: deframer + dispatch_frame"),
         ("dispatch_frame", "  request handling (inside core_service)"),
         ("core_tick", "10 ms control task"), ("core_health_eval", "100 ms health task")]
print(f"{'task':18s} {'bytes':>6s}  worst call chain (frame bytes)")
print("-" * 100)
top = 0
for name, what in tasks:
    if name not in size:
        print(f"{name:18s} {'-':>6s}  (not found)")
        continue
    total, path = worst(name, [])
    chain = " -> ".join(f"{short(p)}({size[p][0]}" + (f"x{bounded[short(p)]}" if short(p) in bounded else "") + ")" for p in path)
    print(f"{name:18s} {total:6d}  {chain}")
    if name != "app_init":
        top = max(top, total)
    else:
        init_total = total
print("-" * 100)
print(f"max main loop (app_step): {top} bytes; start-up (app_init): {init_total} bytes; "
      f"worst overall: {max(top, init_total)} bytes (Cortex-M4 Thumb, arm-none-eabi-gcc, -Os as the image)")
if external:
    print("not counted (outside sb_proto/sb_config/sb_core/sb_app, 0 bytes assumed): " + ", ".join(sorted(external)))
if bounded_used:
    print("bounded recursion counted at its maximum depth (SB_STACK_RECURSION): " + ", ".join(sorted(bounded_used)))
if indirect:
    print("WARNING: indirect calls not followed in: " + ", ".join(sorted(short(i) for i in indirect)))
if dynamic:
    print("WARNING: non-static frames: " + ", ".join(sorted(dynamic)))
rc = 0
sys.stdout.flush()
if recursive:
    print("FAIL: recursion (unbounded stack): " + "; ".join(sorted(recursive)), file=sys.stderr)
    rc = 1
if limit and max(top, init_total) > limit:
    print(f"FAIL: worst case {max(top, init_total)} bytes > SB_STACK_LIMIT {limit}", file=sys.stderr)
    rc = 1
sys.exit(rc)
PY
