#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""QEMU boot test of the CAN drive build (slambase-fw-can-qemu).

QEMU's netduinoplus2 has no bxCAN model: the controller never acknowledges
init mode. The firmware must still boot within its bounded waits, answer
the Core, and report both CiA 402 drives offline (MOTION / CONTROLLER_DOWN,
FATAL, instances 0 and 1: behaviour.md HE-1 and MS-8), so that motion stays
inhibited: a drive command is answered and the odometry does not move.

    can_boot.py --sim qemu_sim.py --basectl BASECTL   (run_qemu.py pty ...)
"""
import argparse
import json
import subprocess
import sys
import time


# basectl's answer timeout on the wall clock: the firmware in QEMU on a
# loaded host may answer a second late (its own latency, protocol.md §5,
# is measured on its own clock: link.max_latency_ms); not a spec bound.
ANSWER_TIMEOUT_MS = "5000"


def basectl(exe, port, *args):
    p = subprocess.run([exe, "--port", port, "--json", "--timeout", ANSWER_TIMEOUT_MS, *args],
                       stdin=subprocess.DEVNULL, capture_output=True, timeout=60)
    try:
        return json.loads(p.stdout.decode())
    except ValueError:
        return {"ok": False, "raw": p.stdout.decode()[:300], "err": p.stderr.decode()[:300]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--basectl", required=True)
    a = ap.parse_args()
    sim = subprocess.Popen([sys.executable, a.sim], stdin=subprocess.DEVNULL,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    fails = 0

    def check(what, ok, detail=""):
        nonlocal fails
        print(f"{'ok  ' if ok else 'FAIL'} {what}" + ("" if ok else f": {detail}"))
        fails += 0 if ok else 1

    try:
        line = sim.stdout.readline().decode().strip()
        if not line.startswith("uart: "):
            print(f"FAIL: no pty from {a.sim}: {line!r} {sim.stderr.read(400)!r}")
            return 1
        port = line[len("uart: "):]
        info = basectl(a.basectl, port, "info")
        check("boots and answers CONNECT_BASE (model 'base')",
              info.get("ok") is True and info.get("model") == "base", repr(info))
        # The drives are declared offline once the master gives up waiting
        # for their boot-up (boot_wait_ms, 1 s) plus one health period:
        # poll for up to 5 s.
        t0 = time.monotonic()
        while True:
            h = basectl(a.basectl, port, "health")
            codes = {e.get("code"): e for e in h.get("errors", [])}
            if "0x04030000" in codes or time.monotonic() - t0 > 5.0:
                break
            time.sleep(0.2)
        print(f"     (drives listed offline {time.monotonic() - t0:.1f} s after the first answer)")
        for code, msg in (("0x04030000", "Left drive offline"), ("0x04030001", "Right drive offline")):
            e = codes.get(code)
            check(f"health lists {code} FATAL '{msg}'",
                  e is not None and e.get("level") == "FATAL" and e.get("message") == msg, repr(h))
        check("health_flag has the FATAL bit (0x04)",
              int(h.get("health_flag", "0x0"), 16) & 0x04 == 0x04, repr(h))
        d = basectl(a.basectl, port, "drive", "0.2", "0", "--for", "0.5")
        check("drive 0.2 m/s is answered every time",
              d.get("ok") is True and d.get("answers") == d.get("sent") and d.get("sent", 0) >= 5,
              repr(d))
        check("no motion with the drives offline (x 0 mm, heading 0 deg)",
              d.get("x_mm") == 0 and d.get("heading_deg") == 0, repr(d))
    finally:
        sim.terminate()
        try:
            sim.wait(timeout=5)
        except subprocess.TimeoutExpired:
            sim.kill()
    print("can_boot: " + ("PASS" if fails == 0 else f"FAIL ({fails})"))
    return 0 if fails == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
