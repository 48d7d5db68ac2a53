#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Late answers and the missing first byte (issue 17): basectl against a
scripted base on a real pty. Python 3 standard library only.

    python3 tests/integration/test_link_resync.py --basectl PATH/basectl [--vectors frames.tsv]

Answers carry no request tag (protocol.md §5: clients match them by
position). A client that gave up on a request (timeout) leaves its answer on
the way; the next exchange used to start with tcflush only, which drops what
has arrived and nothing else. When the late answer's first byte had arrived
and the rest had not, the next client read the rest as its own answer: "an
answer without its first byte" (qemu.pty under load: the firmware in QEMU
behind the socket bridge answers late and in pieces). When the whole late
answer came after the flush, the next client silently took it for its own.

The scripted base plays both orders deterministically (no timing races: it
waits for the next request to arrive, which basectl sends after its flush):
  1. split: the answer to an abandoned GET_BASE_STATUS, first byte before the
     next client's flush, the rest after it;
  2. whole: the same answer entirely after the next client's flush, the next
     client asking for CONNECT_BASE.
Expected (E3, E6 of frames.tsv): the next client's own answer, exit 0.
SYNC and ECHO frames are echoed verbatim as protocol.md §6 says. Prints
"N passed, M failed" last.
"""
import argparse
import json
import os
import select
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

R = {"passed": 0, "failed": 0}


def check(name, cond, detail=""):
    R["passed" if cond else "failed"] += 1
    print(("PASS " if cond else "FAIL ") + name + ("" if cond or not detail else f": {detail}"),
          flush=True)


def load_vectors(path):
    rows = {}
    with open(path, encoding="utf-8") as f:
        f.readline()
        for line in f:
            cols = line.rstrip("\n").split("\t")
            if len(cols) >= 4:
                rows[cols[0]] = bytes.fromhex(cols[3])
    return rows


def frames_in(buf):
    """Splits complete frames (short 0x10 / long 0x50) off the front of buf;
    returns (frames, rest). Bytes that start no frame are skipped."""
    out = []
    while buf:
        if buf[0] == 0x10 and len(buf) >= 2:
            total = 2 + buf[1] + 1
        elif buf[0] == 0x50 and len(buf) >= 3:
            total = 3 + (buf[1] | (buf[2] << 8)) + 1
        elif buf[0] in (0x10, 0x50):
            break
        else:
            buf = buf[1:]
            continue
        if len(buf) < total:
            break
        out.append(bytes(buf[:total]))
        buf = buf[total:]
    return out, buf


class ScriptedBase:
    """Answers on the master side of a pty; the first request of kind
    `held` is answered late, as `mode` says."""

    def __init__(self, held, late_answer, answers, mode):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.port = os.ttyname(self.slave)
        self.held, self.late, self.answers, self.mode = held, late_answer, answers, mode
        self.state = "waiting"  # -> holding -> head_sent -> done
        self.release_head = threading.Event()
        self.log = []
        self.stop = False
        self.t = threading.Thread(target=self.run, daemon=True)
        self.t.start()

    def run(self):
        buf = b""
        while not self.stop:
            if self.state == "holding" and self.release_head.is_set() and self.mode == "split":
                os.write(self.master, self.late[:1])  # lands before the next flush
                self.state = "head_sent"
            r, _, _ = select.select([self.master], [], [], 0.02)
            if not r:
                continue
            try:
                buf += os.read(self.master, 4096)
            except OSError:
                return
            frames, buf = frames_in(buf)
            for fr in frames:
                self.log.append(fr.hex(" ").upper())
                if self.state == "waiting" and fr == self.held:
                    self.state = "holding"
                    continue
                if self.state in ("holding", "head_sent") and self.release_head.is_set():
                    rest = self.late[1:] if self.state == "head_sent" else self.late
                    os.write(self.master, rest)  # after the next client's flush
                    self.state = "done"
                if is_sync_or_echo(fr):
                    os.write(self.master, fr)  # SYNC / ECHO: verbatim (§6)
                elif fr in self.answers:
                    os.write(self.master, self.answers[fr])

    def close(self):
        self.stop = True
        self.t.join(timeout=2)
        os.close(self.master)
        os.close(self.slave)


def is_sync_or_echo(fr):
    cmd = fr[2] if fr[0] == 0x10 else fr[3]
    return cmd in (0x00, 0x01)


def basectl(exe, port, *args, timeout_ms=None):
    cmd = [exe, "--port", port, "--json"]
    if timeout_ms is not None:
        cmd += ["--timeout", str(timeout_ms)]
    p = subprocess.run(cmd + list(args), stdin=subprocess.DEVNULL, capture_output=True,
                       timeout=30)
    obj = None
    try:
        obj = json.loads(p.stdout.decode())
    except ValueError:
        pass
    return p.returncode, obj, p.stdout.decode().strip()[:300] + " " + p.stderr.decode().strip()[:300]


def case(exe, vec, mode, second_cmd, second_req, second_ans, want):
    base = ScriptedBase(vec["E1"], vec["E3"], {vec["E1"]: vec["E3"], second_req: second_ans},
                        mode)
    try:
        rc, o, d = basectl(exe, base.port, "status", timeout_ms=200)
        check(f"{mode}: the abandoned request times out (exit 5)", rc == 5, f"rc={rc} {d}")
        base.release_head.set()
        time.sleep(0.2)  # the late head byte is queued on the pty by now
        rc, o, d = basectl(exe, base.port, second_cmd)
        check(f"{mode}: the next client gets its own answer ({want[0]})",
              rc == 0 and o is not None and want[1](o), f"rc={rc} {d}")
        reqs = [h for h in base.log if not is_sync_or_echo(bytes.fromhex(h))]
        check(f"{mode}: the base saw exactly the two requests", len(reqs) == 2, repr(base.log))
        check(f"{mode}: the late answer was sent", base.state == "done", base.state)
    finally:
        base.close()


def main():
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser()
    ap.add_argument("--basectl", required=True)
    ap.add_argument("--vectors", default=str(here / "../vectors/frames.tsv"))
    a = ap.parse_args()
    vec = load_vectors(a.vectors)
    # E3: 87 %, charging + on dock; E6: CONNECT_BASE answer, model "ref base"
    case(a.basectl, vec, "split", "status", vec["E1"], bytes.fromhex("50 03 00 02 2A 01 7A"),
         ("battery 42 %, not E3's 87 %", lambda o: o.get("battery_pct") == 42))
    case(a.basectl, vec, "whole", "info", vec["E4"], vec["E6"],
         ("CONNECT_BASE model 'ref base'", lambda o: o.get("model") == "ref base"))
    print(f"{R['passed']} passed, {R['failed']} failed")
    return 0 if R["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
