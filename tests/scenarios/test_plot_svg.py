#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""basectl plot writes a valid SVG with both paths: a scenario run in
simulated time gives the odometry and truth CSVs."""
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import simutil  # noqa: E402

SCN = """poll sensors 10
at 0.2 drive 0.25 0.6
at 6.0 drive 0.25 -0.6
at 12.0 stop
end 13
"""


def main():
    a = simutil.args()
    c = simutil.Checks()
    d = tempfile.mkdtemp(prefix="sbplot-")
    scn = os.path.join(d, "s.txt")
    with open(scn, "w") as f:
        f.write(SCN + "at 12.9 expect odom_error <= 5\n")
    truth, odom, svg = (os.path.join(d, n) for n in ("t.csv", "o.csv", "p.svg"))
    r = subprocess.run([a.sim, "--scenario", scn, "--sim-time", "--truth", truth, "--odom", odom],
                       capture_output=True, text=True, timeout=60)
    c.check(r.returncode == 0, "scenario for the plot ran")
    r = subprocess.run([a.basectl, "plot", "--odom", odom, "--truth", truth, "--out", svg],
                       capture_output=True, text=True, timeout=60)
    c.check(r.returncode == 0, "plot exit 0")
    root = ET.parse(svg).getroot()
    ns = "{http://www.w3.org/2000/svg}"
    c.check(root.tag == ns + "svg", "root element is svg")
    lines = {e.get("id"): e for e in root.iter(ns + "polyline")}
    for pid in ("truth-path", "odom-path", "truth-v-left", "truth-v-right"):
        pts = lines[pid].get("points").split() if pid in lines else []
        c.check(len(pts) >= 50, "%s has %d points" % (pid, len(pts)))
    tp = [tuple(map(float, p.split(","))) for p in lines["truth-path"].get("points").split()]
    op = [tuple(map(float, p.split(","))) for p in lines["odom-path"].get("points").split()]
    dx = abs(tp[-1][0] - op[-1][0]) + abs(tp[-1][1] - op[-1][1])
    c.check(dx < 3.0, "paths end at the same place on the plot (%.2f px)" % dx)
    return c.done()


if __name__ == "__main__":
    sys.exit(main())
