#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Worst-case stack of a linked Cortex-M firmware image, from its machine code.

tools/stack_usage.sh analyses the portable libraries from gcc's call graph;
this reads the image itself (the LTO build as flashed, HAL, ISRs and libc
included), so the figure is a bound for exactly what runs:

* frames: each function's stack adjustments in its code (push/stmdb sp!,
  sub sp, vpush), the largest running total over the function's body;
* calls: bl, and b/b.w to the start of another function (tail calls,
  counted as calls: an over-estimate);
* indirect calls (blx rN): the reviewed targets given with --indirect
  CALLER=T1+T2 (names without gcc's .constprop/.part suffixes); a caller
  not listed may call any address-taken function, i.e. any function whose
  address (| 1) appears in a literal pool or a data section (vector table
  excluded): a conservative closure, which on a real image usually ends
  in a false cycle and so asks for the review;
* the bound: the main path (Reset_Handler) + one interrupt (all IRQs and
  SysTick share one priority here, so they do not nest) + a fault handler
  (HardFault preempts an interrupt) + NMI, each exception adding its
  hardware frame (8 words, plus 4 bytes of alignment).

Recursion (a cycle in the call graph) or a stack adjustment by a register
fails the analysis. Usage:
    tools/stack_image.py IMAGE.elf [--limit BYTES] [--reserved BYTES]
                         [--indirect CALLER=T1+T2 ...]
"""
import argparse
import re
import subprocess
import sys

FRAME = 32 + 4  # basic exception frame + alignment padding (no FP context: soft-float)

p = argparse.ArgumentParser()
p.add_argument("elf")
p.add_argument("--limit", type=int, default=0,
               help="fail when the bound exceeds this (default: the image's _stack_size)")
p.add_argument("--reserved", type=int, default=0,
               help="the image's stack size (default: its _stack_size symbol)")
p.add_argument("--nm", default="arm-none-eabi-nm")
p.add_argument("--objdump", default="arm-none-eabi-objdump")
p.add_argument("--indirect", action="append", default=[],
               help="CALLER=T1+T2: the targets of CALLER's indirect calls")
p.add_argument("-v", "--verbose", action="store_true")
args = p.parse_args()

if not args.reserved:
    syms = subprocess.run([args.nm, args.elf], check=True, capture_output=True, text=True).stdout
    m = re.search(r"^([0-9a-f]+) [aA] _stack_size$", syms, re.M)
    args.reserved = int(m.group(1), 16) if m else 0
if not args.limit:
    args.limit = args.reserved

dis = subprocess.run([args.objdump, "-d", "--no-show-raw-insn", args.elf],
                     check=True, capture_output=True, text=True).stdout

func_re = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
insn_re = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
funcs = {}     # name -> dict(frame, calls, tails, indirect, dynamic)
by_addr = {}
cur = None
pools = []     # literal words seen in code
for line in dis.splitlines():
    m = func_re.match(line)
    if m:
        addr, name = int(m.group(1), 16), m.group(2)
        cur = {"name": name, "run": 0, "frame": 0, "calls": set(), "tails": set(),
               "indirect": False, "dynamic": False}
        funcs[name] = cur
        by_addr[addr] = name
        continue
    if line.startswith("Disassembly of section"):
        cur = None
        continue
    m = insn_re.match(line)
    if not m or cur is None:
        continue
    mn, ops = m.group(2), m.group(3).split("@")[0].strip()
    if mn == ".word":
        try:
            pools.append(int(ops.split()[0], 16))
        except ValueError:
            pass
        continue
    delta = 0
    if mn in ("push", "push.w") or (mn.startswith("stmdb") and ops.startswith("sp!")):
        delta = 4 * len(re.findall(r"r\d+|fp|ip|lr|sl|sb", ops.split("{", 1)[1]))
    elif mn in ("vpush", "vpush.64"):
        regs = ops.split("{", 1)[1]
        n = len(re.findall(r"d\d+", regs))
        rng = re.findall(r"d(\d+)-d(\d+)", regs)
        n += sum(int(b) - int(a) for a, b in rng)
        delta = 8 * n
    elif mn in ("pop", "pop.w") or (mn.startswith("ldmia") and ops.startswith("sp!")):
        delta = -4 * len(re.findall(r"r\d+|fp|ip|lr|sl|sb|pc", ops.split("{", 1)[1]))
    elif mn in ("sub", "sub.w", "subw", "subs") and re.match(r"sp,\s*(sp,\s*)?#", ops):
        delta = int(ops.rsplit("#", 1)[1], 0)
    elif mn in ("add", "add.w", "addw", "adds") and re.match(r"sp,\s*(sp,\s*)?#", ops):
        delta = -int(ops.rsplit("#", 1)[1], 0)
    elif mn.startswith(("sub", "add")) and re.match(r"sp,\s*(sp,\s*)?r", ops):
        cur["dynamic"] = True
    if delta:
        cur["run"] = max(cur["run"] + delta, 0)
        cur["frame"] = max(cur["frame"], cur["run"])
    if mn in ("bl", "blx") and "<" in ops:
        tgt = re.search(r"<([^>+]+)>", ops)
        if tgt:
            cur["calls"].add(tgt.group(1))
    elif mn.startswith("blx"):
        cur["indirect"] = True
    elif re.match(r"^b(\.w|\.n)?$", mn) and "<" in ops and "+" not in ops:
        tgt = re.search(r"<([^>]+)>", ops).group(1)
        if tgt != cur["name"]:
            cur["tails"].add(tgt)

# Data words: every allocated section but the vector table.
dump = subprocess.run([args.objdump, "-s", args.elf], check=True, capture_output=True,
                      text=True).stdout
vectors = []
sec = None
for line in dump.splitlines():
    m = re.match(r"^Contents of section (\S+):", line)
    if m:
        sec = m.group(1)
        continue
    m = re.match(r"^ ([0-9a-f]+) ((?:[0-9a-f]{1,8} ?){1,4})", line)
    if not m or sec is None or sec.startswith((".debug", ".comment", ".ARM.attributes")):
        continue
    for w in m.group(2).split():
        if len(w) != 8:
            continue
        v = int.from_bytes(bytes.fromhex(w), "little")
        (vectors if sec == ".isr_vector" else pools).append(v)

taken = sorted({by_addr[v & ~1] for v in pools if (v & 1) and (v & ~1) in by_addr})
if args.verbose:
    print("address-taken functions:", ", ".join(taken))

def base(n):
    return n.split(".", 1)[0]


reviewed = {}
for spec in args.indirect:
    caller, _, targets = spec.partition("=")
    reviewed[caller] = [t for t in targets.split("+") if t]
by_base = {}
for n in funcs:
    by_base.setdefault(base(n), []).append(n)
memo, failures = {}, []


def worst(name, stack):
    if name in memo:
        return memo[name]
    f = funcs.get(name)
    if f is None:
        failures.append(f"call to unknown code {name}")
        return (0, [name])
    if name in stack:
        failures.append("recursion: " + " -> ".join(stack[stack.index(name):] + [name]))
        return (0, [name])
    if f["dynamic"]:
        failures.append(f"{name}: stack adjusted by a register")
    callees = set(f["calls"]) | set(f["tails"])
    if f["indirect"]:
        if base(name) in reviewed:
            for t in reviewed[base(name)]:
                if t not in by_base:
                    failures.append(f"{name}: reviewed indirect target {t} not in the image")
                callees |= set(by_base.get(t, []))
        else:
            callees |= set(taken)
            if args.verbose:
                print(f"{name}: indirect call, any address-taken function assumed")
    best = (0, [])
    for c in sorted(callees):
        r = worst(c, stack + [name])
        if r[0] > best[0]:
            best = r
    res = (f["frame"] + best[0], [name] + best[1])
    memo[name] = res
    return res


names = [by_addr.get(v & ~1) for v in vectors[1:]]  # [0] is the initial SP
handlers = {n for n in names if n}
main = worst("Reset_Handler", [])
faults = [n for n in ("HardFault_Handler", "MemManage_Handler", "BusFault_Handler",
                      "UsageFault_Handler") if n in handlers]
irqs = sorted(handlers - set(faults) - {"Reset_Handler", "NMI_Handler"})


def top(group):
    best = (0, ["-"])
    for n in group:
        r = worst(n, [])
        if r[0] > best[0]:
            best = r
    return best


irq, fault = top(irqs), top(faults)
nmi = worst("NMI_Handler", []) if "NMI_Handler" in handlers else (0, ["-"])


def chain(r):
    return " -> ".join(f"{n}({funcs[n]['frame']})" if n in funcs else n for n in r[1])


total = main[0] + FRAME + irq[0] + FRAME + fault[0] + FRAME + nmi[0]
print(f"image: {args.elf}")
print(f"main (Reset_Handler)      {main[0]:5d} B  {chain(main)}")
print(f"+ interrupt (+{FRAME} frame)  {irq[0]:5d} B  {chain(irq)}")
print(f"+ fault (+{FRAME} frame)      {fault[0]:5d} B  {chain(fault)}")
print(f"+ NMI (+{FRAME} frame)        {nmi[0]:5d} B  {chain(nmi)}")
line = f"worst-case stack bound: {total} B"
if args.reserved:
    line += f" of {args.reserved} B reserved (margin {args.reserved - total} B)"
print(line)
rc = 0
for f in sorted(set(failures)):
    print("FAIL:", f, file=sys.stderr)
    rc = 1
if args.limit and total > args.limit:
    print(f"FAIL: bound {total} B > limit {args.limit} B", file=sys.stderr)
    rc = 1
sys.exit(rc)
