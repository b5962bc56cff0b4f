"""bench/tick_memops.py (the command docs/architecture.md shows) against an independent count.

The script sums callgrind's per-instruction costs of one tick and classifies each instruction
from the disassembly. Its instruction total must equal callgrind's own program totals over
the same two runs (what bench/tick_instructions.sh reads), and its loads and stores must be
a plausible share of them: every tick reads its parameters and writes its record, so neither
count can be zero, and neither can exceed the instructions.
"""

import re
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT


def _collected(easc: str, ticks: int) -> int:
    p = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", easc, "bench", "friction",
         "--repeats", "1", "--batch", "1", "--ticks", str(ticks)],
        capture_output=True, text=True, timeout=300, check=True)
    return int(re.search(r"Collected : (\d+)", p.stderr).group(1))


@pytest.mark.skipif(not (shutil.which("valgrind") and shutil.which("objdump")),
                    reason="needs valgrind and objdump")
def test_tick_memops_agrees_with_callgrind_totals(easc_bin):
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "tick_memops.py"), easc_bin],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    m = re.search(r"friction: (\d+) instructions, (\d+) loads, (\d+) stores per tick", out)
    assert m, out
    instructions, loads, stores = map(int, m.groups())
    reference = (_collected(easc_bin, 220_000) - _collected(easc_bin, 20_000)) / 200_000
    assert abs(instructions - reference) <= 1, (instructions, reference)
    # the record alone is 16 stores (TickRecord's fields), its parameters more loads than that
    assert 16 <= stores < instructions, out
    assert 16 <= loads < instructions, out
