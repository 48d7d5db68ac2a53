#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Benchmark (CTest bench.latency): the firmware as a Linux process on a busy
machine. slambase-sim on a pty, normal scheduling and --rt (SCHED_FIFO 50,
mlockall), each on an idle machine and while stress-ng --cpu 2 keeps both
cores busy; basectl bench measures the answer latency of one request at a
time (p50 / p99 / max, µs, on the host's monotonic clock) and floods
pipelined requests (lost, malformed, out of order).

    bench_latency.py --sim SIM --basectl BASECTL [--count N] [--flood N]

Prints one table row per case and "N passed, M failed" last. It asserts
what the protocol requires whatever the load (protocol.md §4.5: every
request answered exactly once, in order: flood lost = malformed =
out_of_order = 0); the latencies are figures to read, not a pass mark: a
bound on them would be a bound on the host's scheduler. Rows that cannot
run (no stress-ng, --rt not permitted) are printed as skipped with the
reason.
"""
import argparse
import json
import shutil
import subprocess
import sys
import os

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import simutil  # noqa: E402


def bench(a, rt, load):
    extra = ["--rt"] if rt else []
    try:
        sim = simutil.Sim(a.sim, truth=False, extra=extra)
    except RuntimeError as e:
        return None, str(e)
    stress = None
    try:
        if load:
            stress = subprocess.Popen(["stress-ng", "--cpu", "2", "--timeout", "300s", "--quiet"])
        p = simutil.run(a.basectl, sim.link, "--json", "bench", "--count", str(a.count),
                        "--flood", str(a.flood), timeout=300)
        try:
            return json.loads(p.stdout), p.stderr.strip()
        except ValueError:
            return None, (p.stdout + p.stderr).strip()[:300]
    finally:
        if stress is not None:
            stress.terminate()
            stress.wait()
        sim.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--basectl", required=True)
    ap.add_argument("--count", type=int, default=2000)
    ap.add_argument("--flood", type=int, default=50000)
    a = ap.parse_args()
    c = simutil.Checks()
    have_stress = shutil.which("stress-ng") is not None
    print("| scheduling | load | p50 µs | p99 µs | max µs | flood sent | lost | malformed "
          "| out of order | req/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for rt in (False, True):
        for load in (False, True):
            sched = "SCHED_FIFO 50 (--rt)" if rt else "SCHED_OTHER"
            what = "stress-ng --cpu 2" if load else "idle"
            if load and not have_stress:
                print(f"| {sched} | {what} | skipped: stress-ng missing (apt-get install stress-ng) |")
                continue
            o, err = bench(a, rt, load)
            if o is None and rt and "not permitted" in err:
                print(f"| {sched} | {what} | skipped: {err.splitlines()[-1][:120]} |")
                continue
            if o is None:
                c.check(False, f"{sched}, {what}: bench produced figures ({err})")
                continue
            lat, fl = o.get("latency_us", {}), o.get("flood", {})
            print(f"| {sched} | {what} | {lat.get('p50')} | {lat.get('p99')} | {lat.get('max')} "
                  f"| {fl.get('sent')} | {fl.get('lost')} | {fl.get('malformed')} "
                  f"| {fl.get('out_of_order')} | {fl.get('requests_per_s')} |", flush=True)
            c.check(lat.get("count") == a.count,
                    f"{sched}, {what}: {a.count} single requests all answered")
            c.check(fl.get("sent") == a.flood and fl.get("answered") == a.flood
                    and fl.get("lost") == 0 and fl.get("malformed") == 0
                    and fl.get("out_of_order") == 0,
                    f"{sched}, {what}: flood answered exactly once each, in order (§4.5)")
    return c.done()


if __name__ == "__main__":
    sys.exit(main())
