#!/usr/bin/env python3
"""Memory operations per 1-DOF tick of easc binaries, next to their instructions.

For each binary, callgrind counts every instruction's executions in `easc bench <s> --batch 1
--repeats 1 --ticks T` at T = 20,000 and 220,000; the difference over 200,000 ticks is one
tick's work, set-up cancelled. Each instruction executed once per tick is then read from the
binary's disassembly (objdump) and counted as a load, a store (a read-modify-write as both)
or neither. Loads and stores are what the two messages cost when they go through memory
instead of registers, which instruction counts alone do not show: at equal instruction
counts a tick with more of them runs slower on this machine.

Usage: bench/tick_memops.py EASC [EASC...] [--scenario friction]
Needs valgrind and objdump. Load-independent, like bench/tick_instructions.sh.
"""
import argparse
import collections
import re
import subprocess
import sys
import tempfile

MEM = re.compile(r"(BYTE|WORD|DWORD|QWORD|XMMWORD|YMMWORD|ZMMWORD) PTR \[")


def costs(path):
    """Instruction address -> executions, from a callgrind file with --dump-instr=yes."""
    cnt = collections.Counter()
    addr = 0
    skip = False
    with open(path) as f:
        for line in f:
            if line.startswith("calls="):
                skip = True  # the next line is the call's inclusive cost
                continue
            m = re.match(r"^(0x[0-9a-f]+|\+\d+|-\d+|\*)\s+\S+(?:\s+(\d+))?", line)
            if not m:
                continue
            a = m.group(1)
            if a.startswith("0x"):
                addr = int(a, 16)
            elif a[0] in "+-":
                addr += int(a)
            if skip:
                skip = False
                continue
            if m.group(2):
                cnt[addr] += int(m.group(2))
    return cnt


def profile(exe, scenario, ticks):
    with tempfile.NamedTemporaryFile(suffix=".cg") as out:
        subprocess.run(
            ["valgrind", "--tool=callgrind", "--dump-instr=yes", f"--callgrind-out-file={out.name}",
             exe, "bench", scenario, "--repeats", "1", "--batch", "1", "--ticks", str(ticks)],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return costs(out.name)


def disassembly(exe):
    text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", "-M", "intel", exe],
                          check=True, capture_output=True, text=True).stdout
    ins = {}
    for line in text.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(.*)", line)
        if m:
            ins[int(m.group(1), 16)] = m.group(2).strip()
    return ins


def classify(ins):
    """(loads, stores) of one instruction in Intel syntax."""
    m = re.match(r"(\S+)\s*(.*)", ins)
    if not m:
        return 0, 0
    op, args = m.groups()
    if not MEM.search(args) or op.startswith(("lea", "nop")):
        return 0, 0
    dest = MEM.match(args) is not None and not op.startswith(("cmp", "test", "ucomi", "comi"))
    if dest:
        return (0, 1) if op.startswith(("mov", "vmov")) else (1, 1)
    return 1, 0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("easc", nargs="+")
    p.add_argument("--scenario", default="friction")
    a = p.parse_args()
    for exe in a.easc:
        lo, hi = profile(exe, a.scenario, 20_000), profile(exe, a.scenario, 220_000)
        ins = disassembly(exe)
        per = {k: (hi[k] - lo.get(k, 0)) / 200_000 for k in hi}
        total = sum(per.values())
        loads = stores = 0.0
        for k, n in per.items():
            if n >= 0.5 and k in ins:
                l, s = classify(ins[k])
                loads += l * n
                stores += s * n
        print(f"{exe}: {a.scenario}: {total:.0f} instructions, {loads:.0f} loads, "
              f"{stores:.0f} stores per tick")


if __name__ == "__main__":
    sys.exit(main())
