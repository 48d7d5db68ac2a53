#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""tools/stack_image.py on a hand-written image: a fake objdump/nm print a
small disassembly and vector table whose worst case is computed here by
hand, then recursion, an unreviewed indirect call and the limit."""
import os
import stat
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "..", "tools", "stack_image.py")

# Frames by hand:
#   Reset_Handler: push {r4, r5, r6, lr} = 16, sub sp, #40 -> 56; calls main_work
#   main_work:     stmdb sp!, {r4, r5, r6, r7, r8, lr} = 24, sub.w sp, sp, #200 -> 224;
#                  calls leaf (bl) and, indirectly, sink_a or sink_b (reviewed)
#   leaf:          push {r3, lr} = 8
#   sink_a:        push {r4, lr} = 8, sub sp, #8 -> 16;  sink_b: push {lr} -> 4, tail b.w leaf
#   USART1_IRQHandler: push {r4, lr} = 8 -> uart_isr: push {r4, r5, r6, lr} = 16 -> 24
#   HardFault_Handler: 0 -> b.w fault_from_frame: push {r3, lr} = 8
#   NMI_Handler: push {r3, lr} = 8
# main = 56 + 224 + max(leaf 8, sink_a 16, sink_b 4 + 8) = 296
# bound = 296 + 36 + 24 + 36 + 8 + 36 + 8 = 444
DISASM_OK = """
x.elf:     file format elf32-littlearm

Disassembly of section .text:

08000100 <Reset_Handler>:
 8000100:\tpush\t{r4, r5, r6, lr}
 8000102:\tsub\tsp, #40\t@ 0x28
 8000104:\tbl\t8000200 <main_work>
 8000108:\tadd\tsp, #40
 800010a:\tpop\t{r4, r5, r6, pc}
 800010c:\t.word\t0x08000301

08000200 <main_work>:
 8000200:\tstmdb\tsp!, {r4, r5, r6, r7, r8, lr}
 8000204:\tsub.w\tsp, sp, #200\t@ 0xc8
 8000208:\tbl\t8000280 <leaf>
 800020c:\tblx\tr3
 800020e:\tadd.w\tsp, sp, #200
 8000212:\tldmia.w\tsp!, {r4, r5, r6, r7, r8, pc}
 8000216:\t.word\t0x08000321

08000280 <leaf>:
 8000280:\tpush\t{r3, lr}
 8000282:\tpop\t{r3, pc}

08000300 <sink_a>:
 8000300:\tpush\t{r4, lr}
 8000302:\tsub\tsp, #8
 8000304:\tadd\tsp, #8
 8000306:\tpop\t{r4, pc}

08000320 <sink_b>:
 8000320:\tpush\t{lr}
 8000322:\tb.w\t8000280 <leaf>

08000400 <USART1_IRQHandler>:
 8000400:\tpush\t{r4, lr}
 8000402:\tbl\t8000420 <uart_isr>
 8000406:\tpop\t{r4, pc}

08000420 <uart_isr>:
 8000420:\tpush\t{r4, r5, r6, lr}
 8000422:\tpop\t{r4, r5, r6, pc}

08000440 <HardFault_Handler>:
 8000440:\tb.w\t8000460 <fault_from_frame>

08000460 <fault_from_frame>:
 8000460:\tpush\t{r3, lr}
 8000462:\tb.n\t8000462 <fault_from_frame+0x2>

08000480 <NMI_Handler>:
 8000480:\tpush\t{r3, lr}
 8000482:\tb.n\t8000482 <NMI_Handler+0x2>
"""
# vector table: SP, Reset, NMI, HardFault, then USART1 (thumb bit set)
VECTORS = """
x.elf:     file format elf32-littlearm

Contents of section .isr_vector:
 8000000 00040020 01010008 81040008 41040008  ... .
 8000010 01040008                             ....
"""
NM = "00000200 A _stack_size\n"


def fake_tools(tmp, disasm):
    with open(os.path.join(tmp, "dis.txt"), "w") as f:
        f.write(disasm)
    with open(os.path.join(tmp, "vec.txt"), "w") as f:
        f.write(VECTORS)
    od = os.path.join(tmp, "objdump")
    with open(od, "w") as f:
        f.write("#!/bin/sh\ncase \"$1\" in -d) cat %s/dis.txt;; -s) cat %s/vec.txt;; esac\n"
                % (tmp, tmp))
    nm = os.path.join(tmp, "nm")
    with open(nm, "w") as f:
        f.write("#!/bin/sh\nprintf '%s'\n" % NM.replace("\n", "\\n"))
    for p in (od, nm):
        os.chmod(p, os.stat(p).st_mode | stat.S_IEXEC)
    return od, nm


def run(disasm, *extra):
    with tempfile.TemporaryDirectory() as tmp:
        od, nm = fake_tools(tmp, disasm)
        r = subprocess.run([sys.executable, TOOL, "x.elf", "--objdump", od, "--nm", nm, *extra],
                           capture_output=True, text=True)
        return r.returncode, r.stdout + r.stderr


failures = 0


def check(cond, what, out):
    global failures
    if not cond:
        failures += 1
        print(f"FAIL: {what}\n{out}")
    else:
        print(f"ok: {what}")


rc, out = run(DISASM_OK, "--indirect", "main_work=sink_a+sink_b")
check(rc == 0 and "296 B  Reset_Handler(56) -> main_work(224) -> sink_a(16)" in out, "main path 296 B", out)
check("worst-case stack bound: 444 B of 512 B reserved (margin 68 B)" in out,
      "bound 444 B against _stack_size 512", out)
rc, out = run(DISASM_OK, "--indirect", "main_work=sink_a+sink_b", "--limit", "443")
check(rc == 1 and "bound 444 B > limit 443 B" in out, "limit one byte short fails", out)
# Unreviewed: every address-taken function (sink_a, sink_b) is assumed: same
# worst case here, and no failure (no cycle).
rc, out = run(DISASM_OK)
check(rc == 0 and "444 B" in out, "unreviewed indirect call: address-taken closure", out)
# A reviewed target that is not in the image is an error.
rc, out = run(DISASM_OK, "--indirect", "main_work=sink_c")
check(rc == 1 and "sink_c not in the image" in out, "unknown reviewed target fails", out)
# Recursion: leaf calls main_work.
rec = DISASM_OK.replace(" 8000282:\tpop\t{r3, pc}",
                        " 8000282:\tbl\t8000200 <main_work>\n 8000286:\tpop\t{r3, pc}")
rc, out = run(rec, "--indirect", "main_work=sink_a+sink_b")
check(rc == 1 and "recursion: main_work -> leaf -> main_work" in out, "recursion fails", out)
# A stack adjustment by a register is refused.
dyn = DISASM_OK.replace(" 8000302:\tsub\tsp, #8", " 8000302:\tsub\tsp, r2")
rc, out = run(dyn, "--indirect", "main_work=sink_a+sink_b")
check(rc == 1 and "sink_a: stack adjusted by a register" in out, "dynamic frame fails", out)
sys.exit(1 if failures else 0)
