#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The repository's copies of the normative spec against the project's
shared folder beside the checkout (CTest spec.shared_copy).

    check_spec_copy.py --repo REPO --shared SHARED

Pairs: docs/spec/protocol.md ~ SHARED/docs/protocol.md,
docs/spec/behaviour.md ~ SHARED/docs/behaviour.md,
tests/vectors/frames.tsv ~ SHARED/vectors/frames.tsv.
Exit 0 when every pair is identical; 1 on any difference, with the first
differing line of each pair and the command that copies the update in
(then follow what changed in the code); 77 (skipped) when SHARED does not
exist, as in a user's clone with nothing beside it.
"""
import argparse
import sys
from pathlib import Path

PAIRS = [
    ("docs/spec/protocol.md", "docs/protocol.md"),
    ("docs/spec/behaviour.md", "docs/behaviour.md"),
    ("tests/vectors/frames.tsv", "vectors/frames.tsv"),
]


def first_difference(a, b):
    la, lb = a.splitlines(), b.splitlines()
    for i, (x, y) in enumerate(zip(la, lb)):
        if x != y:
            return i + 1, x, y
    n = min(len(la), len(lb))
    return n + 1, (la[n] if n < len(la) else "<end>"), (lb[n] if n < len(lb) else "<end>")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repo", required=True)
    ap.add_argument("--shared", required=True)
    a = ap.parse_args()
    repo, shared = Path(a.repo), Path(a.shared)
    if not shared.is_dir():
        print(f"SKIP: no shared spec folder at {shared} (a clone on its own uses its copies)")
        return 77
    bad = 0
    for mine, theirs in PAIRS:
        m, t = repo / mine, shared / theirs
        if not t.is_file():
            print(f"FAIL {mine}: {t} is missing from the shared folder")
            bad += 1
            continue
        if not m.is_file():
            print(f"FAIL {mine}: missing; copy it in: cp {t} {m}")
            bad += 1
            continue
        a_txt = m.read_bytes().decode("utf-8", "replace")
        b_txt = t.read_bytes().decode("utf-8", "replace")
        if m.read_bytes() == t.read_bytes():
            print(f"PASS {mine} is identical to {t}")
            continue
        line, x, y = first_difference(a_txt, b_txt)
        print(f"FAIL {mine} differs from {t} from line {line}:\n  ours:   {x[:160]}\n  shared: {y[:160]}\n"
              f"  the shared spec changed: copy it in (cp {t} {m}) and follow what changed")
        bad += 1
    print(f"{len(PAIRS) - bad} passed, {bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
