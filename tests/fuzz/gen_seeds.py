#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Seed corpora for the fuzz targets from the golden frames (frames.tsv).

Usage: gen_seeds.py FRAMES_TSV OUT_DIR

Writes OUT_DIR/<target>/<row id> for every core_to_base row:
  frame  T_byte byte, feed ops carrying the frame, then a quiet gap
  app    configuration byte, inject ops carrying the frame, then 30 ms
  msg    the request decoder for the row's sub-command with its arguments
         (other CMDs: the frame codec round trip of the payload)
and, for msg only, one input per base_to_core ANS row: the answer decoder
chosen from the row's meaning, with the ANS body. The input formats are
documented at the top of each tests/fuzz/fuzz_<target>.c.
"""
import os
import sys

# Selector numbers of fuzz_msg.c (enum SEL_*).
SEL = dict(CONNECT_ANS=0, BASE_CONF_ANS=1, STATUS_ANS=2, MOTOR_ANS=3, SENSOR_ANS=4,
           BUMPER_ANS=5, AUTOHOME_ANS=6, DR_ANS=7, POLL_ANS=8, HEALTH_ANS=9,
           ERROR_ANS=10, ANCHOR=11, CONNECT_REQ=12, AUTOHOME_REQ=13,
           SET_MOTOR_REQ=14, SETV_REQ=15, EVENT_REQ=16, HEALTH_REQ=17,
           FRAME_CODEC=18, TABLES=19)
REQ_BY_SUB = {0x10: "CONNECT_REQ", 0x34: "AUTOHOME_REQ", 0x40: "SET_MOTOR_REQ",
              0x41: "SETV_REQ", 0x60: "EVENT_REQ", 0x90: "HEALTH_REQ"}
ANS_BY_MEANING = [("CONNECT_BASE answer", "CONNECT_ANS"), ("GET_BASE_CONF answer", "BASE_CONF_ANS"),
                  ("GET_BASE_STATUS answer", "STATUS_ANS"), ("GET_BASE_MOTOR_DATA answer", "MOTOR_ANS"),
                  ("GET_BASE_SENSOR_DATA answer", "SENSOR_ANS"),
                  ("GET_BASE_BUMPER_DATA answer", "BUMPER_ANS"),
                  ("GET_AUTO_HOME_DATA answer", "AUTOHOME_ANS"),
                  ("SET_V_AND_GET_DEADRECKON answer", "DR_ANS"), ("POLL_BASE_CMD answer", "POLL_ANS"),
                  ("GET_HEALTH answer", "HEALTH_ANS"), ("GET_ERROR answer", "ERROR_ANS"),
                  ("same entry", "ERROR_ANS")]


def ops(frame, quiet_op):
    """Feed/inject ops (op = n - 1, n <= 128) followed by one time op."""
    out = bytearray()
    for i in range(0, len(frame), 128):
        chunk = frame[i:i + 128]
        out.append(len(chunk) - 1)
        out += chunk
    out.append(quiet_op)
    return bytes(out)


def payload_of(frame):
    if frame and frame[0] == 0x50 and len(frame) >= 4:
        return frame[3:-1]
    if frame and frame[0] == 0x10 and len(frame) >= 3:
        return frame[2:-1]
    return b""


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    tsv, out = sys.argv[1], sys.argv[2]
    files = {}
    with open(tsv, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split("\t")
        col = {name: i for i, name in enumerate(header)}
        for line in f:
            cells = line.rstrip("\n").split("\t")
            if len(cells) < len(header):
                continue
            rid, direction = cells[col["id"]], cells[col["direction"]]
            meaning = cells[col["meaning"]]
            raw = bytes.fromhex(cells[col["hex"]])
            name = "".join(c if c.isalnum() or c in "-_" else "_" for c in rid)
            if direction == "core_to_base":
                files[("frame", name)] = bytes([18]) + ops(raw, 0x80 | 30)   # T_byte 20 ms
                files[("app", name)] = bytes([0]) + ops(raw, 0x80 | 30)
                pl = payload_of(raw)
                if len(pl) >= 2 and pl[0] == 0xF8 and pl[1] in REQ_BY_SUB:
                    files[("msg", name)] = bytes([SEL[REQ_BY_SUB[pl[1]]]]) + pl[2:]
                else:
                    cmd = pl[0] if pl else 0
                    files[("msg", name)] = bytes([SEL["FRAME_CODEC"], 0x01, cmd, 0]) + pl[1:]
            elif direction == "base_to_core" and len(raw) >= 5 and raw[0] == 0x50 and raw[3] == 0x02:
                body = raw[4:-1]
                for key, sel in ANS_BY_MEANING:
                    if key in meaning:
                        files[("msg", name)] = bytes([SEL[sel]]) + body
                        if sel == "POLL_ANS" and len(body) > 1 and body[0] == 0xB0:
                            files[("msg", name + "_anchor")] = bytes([SEL["ANCHOR"]]) + body[1:]
                        break
    # One whole session per target: every core_to_base frame, 5 ms apart.
    for target in ("frame", "app"):
        head = bytes([18 if target == "frame" else 0])
        blob = head + b"".join(v[1:] [:-1] + bytes([0x80 | 5])
                               for (t, _), v in sorted(files.items()) if t == target)
        files[(target, "session")] = blob
    for (target, name), blob in sorted(files.items()):
        d = os.path.join(out, target)
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "seed_" + name), "wb") as f:
            f.write(blob)
    print(f"gen_seeds: {len(files)} seeds in {out}")


if __name__ == "__main__":
    main()
