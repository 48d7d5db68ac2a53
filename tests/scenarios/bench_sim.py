#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Simulator benchmark: simulated-time speed on the 10-minute scenario
(target >= 100x) and the odometry accuracy of the 10 m random drive against
the encoder quantisation bound."""
import argparse
import os
import re
import subprocess
import sys


def stats(sim, path):
    r = subprocess.run([sim, "--scenario", path, "--sim-time"], capture_output=True, text=True,
                       timeout=240)
    m = re.search(r"stats: ([\d.]+) s simulated in ([\d.]+) s wall \((\d+)x\).*path ([\d.]+) m, "
                  r"odometry error ([\d.]+) mm \(quantisation bound ([\d.]+) mm\)", r.stdout)
    if not m:
        print(r.stdout, r.stderr)
        raise SystemExit(1)
    return r.returncode, [float(x) for x in m.groups()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--scenarios", required=True)
    a = ap.parse_args()
    rc1, (sim_s, wall_s, _, path, err, bound) = stats(a.sim, os.path.join(a.scenarios, "patrol_10min.txt"))
    speed = sim_s / wall_s if wall_s > 0 else float("inf")
    print("sim-time speed: %.0f s of robot time in %.3f s wall = %.0fx real time (target >= 100x)"
          % (sim_s, wall_s, speed))
    rc2, (_, _, _, path2, err2, bound2) = stats(a.sim, os.path.join(a.scenarios, "random_drive_10m.txt"))
    print("random drive %.2f m: odometry vs ground truth %.3f mm; quantisation bound %.2f mm "
          "(1 count + path x 2 counts / track, 6390 counts/m, track 236 mm)" % (path2, err2, bound2))
    ok = speed >= 100.0 and err2 <= bound2
    print("bench %s" % ("ok" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
