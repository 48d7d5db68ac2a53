# SPDX-License-Identifier: MIT
"""Helpers for the sim_host tool tests: start slambase-sim on a pty."""
import argparse
import os
import subprocess
import tempfile
import time


def args():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--basectl", required=True)
    return ap.parse_args()


class Sim:
    def __init__(self, sim, world=None, truth=True, extra=()):
        self.dir = tempfile.mkdtemp(prefix="sbsim-")
        self.link = os.path.join(self.dir, "base")
        self.truth = os.path.join(self.dir, "truth.csv") if truth else None
        cmd = [sim, "--link", self.link, "--quiet"] + list(extra)
        if world:
            wpath = os.path.join(self.dir, "world.txt")
            with open(wpath, "w") as f:
                f.write(world)
            cmd += ["--world", wpath]
        if self.truth:
            cmd += ["--truth", self.truth]
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.p.stdout.readline()
        if not line.startswith("uart: "):
            err = self.p.stderr.read() if self.p.wait(timeout=5) is not None else ""
            raise RuntimeError("slambase-sim did not start: %r %s" % (line, err.strip()))
        for _ in range(100):
            if os.path.exists(self.link):
                break
            time.sleep(0.01)

    def truth_rows(self):
        rows = []
        with open(self.truth) as f:
            head = f.readline().strip().split(",")
            for line in f:
                if not line.endswith("\n"):
                    break
                rows.append(dict(zip(head, map(float, line.strip().split(",")))))
        return rows

    def close(self):
        self.p.terminate()
        try:
            self.p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()


def run(basectl, port, *a, timeout=60, input=None):
    cmd = [basectl, "--port", port] + list(a)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, input=input)


class Checks:
    def __init__(self):
        self.failed = 0
        self.passed = 0

    def check(self, cond, what):
        if cond:
            self.passed += 1
            print("PASS", what)
        else:
            self.failed += 1
            print("FAIL", what)

    def done(self):
        print("%d passed, %d failed" % (self.passed, self.failed))
        return 0 if self.failed == 0 else 1
