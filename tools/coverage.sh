#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Coverage gate (docs/quality.md): builds a separate tree with SB_COVERAGE=ON
# (gcc --coverage -O0), runs the unit tests and the fuzz corpus replays
# (ctest -L 'unit|fuzz-replay'), then gcovr over proto/ and src/ (tests/,
# sim_host/, hal/ excluded). Prints per-file line and branch tables, the
# functions that were never called, and the totals; fails when line coverage
# < SB_COV_LINE_MIN (90) or branch coverage < SB_COV_BRANCH_MIN (75) percent.
# Usage: tools/coverage.sh [BUILD_DIR]   (default build-cov)
# HTML report: BUILD_DIR/coverage/index.html
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-${SB_COV_BUILD:-build-cov}}
LINE_MIN=${SB_COV_LINE_MIN:-90}
BRANCH_MIN=${SB_COV_BRANCH_MIN:-75}
command -v gcovr >/dev/null || { echo "coverage: gcovr missing (apt-get install gcovr)" >&2; exit 2; }

cmake -S . -B "$BUILD" -DCMAKE_C_COMPILER=gcc -DSB_COVERAGE=ON -DCMAKE_BUILD_TYPE=Debug >/dev/null
cmake --build "$BUILD" -j"$(nproc)" >"$BUILD/.cov_build.log" 2>&1 ||
  { grep -E 'error' "$BUILD/.cov_build.log" | head -n 40 >&2; echo "coverage: build failed" >&2; exit 1; }
find "$BUILD" -name '*.gcda' -delete
ctest --test-dir "$BUILD" -L 'unit|fuzz-replay' --output-on-failure -j"$(nproc)" >"$BUILD/.cov_ctest.log" 2>&1 ||
  { cat "$BUILD/.cov_ctest.log" >&2; echo "coverage: tests failed" >&2; exit 1; }
grep -E '^[0-9]+% tests passed' "$BUILD/.cov_ctest.log"

common=(--root . --object-directory "$BUILD" --filter 'proto/' --filter 'src/'
        --exclude 'tests/' --exclude 'sim_host/' --exclude 'hal/' --exclude-unreachable-branches)
mkdir -p "$BUILD/coverage"
echo "== line coverage per file (proto/ src/)"
gcovr "${common[@]}" --json "$BUILD/coverage/cov.json" --txt - | sed -n '/^File/,$p'
echo "== branch coverage per file"
gcovr "${common[@]}" --branches --txt - | sed -n '/^File/,$p'
gcovr "${common[@]}" --html-details "$BUILD/coverage/index.html" >/dev/null 2>&1 || true

# Functions never called, and the totals, from gcovr's JSON (gcov's own data).
python3 - "$BUILD/coverage/cov.json" "$LINE_MIN" "$BRANCH_MIN" <<'PY'
import json, sys
data = json.load(open(sys.argv[1]))
line_min, branch_min = float(sys.argv[2]), float(sys.argv[3])
lt = lc = bt = bc = 0
uncalled = []
per_dir = {}
for f in data["files"]:
    name = f["file"]
    d = name.split("/")[0]
    s = per_dir.setdefault(d, [0, 0, 0, 0])
    for l in f["lines"]:
        if l.get("gcovr/noncode"):
            continue
        s[0] += 1
        s[1] += 1 if l["count"] > 0 else 0
        for b in l.get("branches", []):
            s[2] += 1
            s[3] += 1 if b["count"] > 0 else 0
    for fn in f.get("functions", []):
        if fn.get("execution_count", 0) == 0:
            uncalled.append(f"{name}:{fn['lineno']}: {fn['name']}")
for d, (a, b, c, e) in sorted(per_dir.items()):
    print(f"coverage {d + '/':7s} lines {b}/{a} = {100.0 * b / max(a, 1):5.1f} %   "
          f"branches {e}/{c} = {100.0 * e / max(c, 1):5.1f} %")
    lt += a; lc += b; bt += c; bc += e
if uncalled:
    print("functions never called:")
    for u in uncalled:
        print("  " + u)
lp, bp = 100.0 * lc / max(lt, 1), 100.0 * bc / max(bt, 1)
print(f"coverage TOTAL   lines {lc}/{lt} = {lp:5.1f} %   branches {bc}/{bt} = {bp:5.1f} %"
      f"   (bar: lines >= {line_min:g} %, branches >= {branch_min:g} %)")
bad = []
if lp < line_min:
    bad.append(f"line coverage {lp:.1f} % < {line_min:g} %")
if bp < branch_min:
    bad.append(f"branch coverage {bp:.1f} % < {branch_min:g} %")
if bad:
    print("coverage: FAIL: " + "; ".join(bad), file=sys.stderr)
    sys.exit(1)
print("coverage: PASS")
PY
