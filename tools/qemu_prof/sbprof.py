#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Per-function instruction profile of the stm32f4 bench image in QEMU.

    tools/qemu_prof/sbprof.py [--elf build-stm32f4/hal/stm32f4/slambase-bench.elf] [--top 30]

Builds the sbprof TCG plugin (gcc, into /tmp), runs the bench image under
-icount shift=0 with the plugin, and prints, for window 0 (the
SET_V_AND_GET_DEADRECKON exchange) and window 1 (passes that run the
control tick without health), the instructions per window executed in
each function (self cost, summed over the bench's rounds, divided by the
number of windows). A measuring tool, not a test.
"""
import argparse
import bisect
import collections
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", "-S", "--defined-only", elf], check=True,
                         capture_output=True, text=True).stdout
    syms = []
    for line in out.splitlines():
        f = line.split()
        if len(f) == 4 and f[2] in "tTwW":
            syms.append((int(f[0], 16) & ~1, int(f[1], 16), f[3]))
    syms.sort()
    return syms


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elf", default=str(ROOT / "build-stm32f4/hal/stm32f4/slambase-bench.elf"))
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--top", type=int, default=30)
    ap.add_argument("--windows", type=int, nargs=2, default=[8, 8],
                    help="windows opened per run for win0/win1 (bench: 8 rounds, 1-3 tick passes each)")
    a = ap.parse_args()
    syms = symbols(a.elf)
    addr = {name: s for s, _, name in syms}
    for m in ("sb_prof_win0", "sb_prof_win1", "sb_prof_off"):
        if m not in addr:
            sys.exit(f"{a.elf} has no {m}: not the bench image?")
    tmp = Path(tempfile.mkdtemp(prefix="sbprof"))
    so = tmp / "libsbprof.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(so), str(HERE / "sbprof.c")],
                   check=True)
    out = tmp / "counts.txt"
    plug = (f"{so},win0=0x{addr['sb_prof_win0']:x},win1=0x{addr['sb_prof_win1']:x},"
            f"off=0x{addr['sb_prof_off']:x},out={out}")
    cmd = [a.qemu, "-M", "netduinoplus2", "-kernel", a.elf, "-display", "none", "-monitor",
           "none", "-semihosting-config", "enable=on,target=native", "-serial", "null",
           "-serial", "null", "-icount", "shift=0,sleep=off", "-plugin", plug]
    bench = subprocess.run(cmd, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    opens = collections.Counter()
    sys.stdout.write(bench.stdout)
    starts = [s for s, _, _ in syms]
    per = [collections.Counter(), collections.Counter()]
    for line in out.read_text().splitlines():
        w, ad, n = line.split()
        ad = int(ad, 16)
        i = bisect.bisect_right(starts, ad) - 1
        name = syms[i][2] if i >= 0 and ad < syms[i][0] + max(syms[i][1], 2) else f"?{ad:#x}"
        per[int(w)][name] += int(n)
    titles = ["window 0: SET_V_AND_GET_DEADRECKON exchange", "window 1: pass with control tick"]
    for w in (0, 1):
        tot = sum(per[w].values())
        print(f"\n{titles[w]}: {tot} instructions in all windows")
        for name, n in per[w].most_common(a.top):
            print(f"  {n:9d} {100.0 * n / max(tot, 1):5.1f}%  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
