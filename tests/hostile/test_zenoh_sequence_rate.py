"""The model's sequence rate under `easc launch` (two processes over Zenoh) is the rate `easc run`
simulates in one process: a model whose sequence layer runs every 10 loop ticks gives
the same energy figures in both hosts; a sequence period longer than half the longest watchdog
(the once-per-plan 100 s) is refused by the watchdog rule of every host, and a ratio beyond the
language's range is refused with a clear error before any process starts."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import EXAMPLES, assert_clean, run

RATES = "rates: { loop: 1 ms, sequence: 1 ms }"
FIGURES = ("budget_sent_J", "energy_exchanged_J", "e_tank_final_J", "e_tank_min_window_J",
           "final_position_error_m", "ticks")


def model(tmp_path, sequence: str):
    src = (EXAMPLES / "paper-adapted.yaml").read_text()
    assert RATES in src
    p = tmp_path / "adapted.yaml"
    p.write_text(src.replace(RATES, f"rates: {{ loop: 1 ms, sequence: {sequence} }}"))
    return p


@pytest.mark.parametrize("sequence", ["10 ms"])
def test_launch_honours_the_sequence_rate_of_easc_run(tmp_path, sequence):
    m = model(tmp_path, sequence)
    one, two = tmp_path / "run", tmp_path / "launch"
    assert_clean(run(["run", str(m), "--out", str(one)], timeout=60), allowed=(0,))
    assert_clean(run(["launch", str(m), "--quiet", "--out", str(two)], timeout=90), allowed=(0,))
    a = json.loads((one / "summary.json").read_text())["figures"]
    s = json.loads((two / "summary.json").read_text())
    b, d = s["figures"], s["distributed"]
    loop = json.loads((two / "loop.json").read_text())
    # the ledger across the link: every quantum sent credited exactly once, nothing refused
    assert d["credited_equals_sent"] is True
    assert loop["rejected"]["total"] == 0
    assert loop["accepted"] == a["ticks"] + 1  # one setpoint per loop tick + the end
    # the plan's budget does not depend on delays; the rest is exact when none occurred
    assert b["ticks"] == a["ticks"]
    if d["late_reports"] == 0:
        for k in FIGURES:
            assert b[k] == pytest.approx(a[k], rel=1e-12, abs=1e-12), k
    else:
        # a late report lets the sequence layer adapt one sequence period on an older tank:
        # the tank can differ by at most what flows through the port in that period (the
        # largest ΣΔH_ex + ΣΔH_budget over any window of one sequence period of the run)
        rows = list(csv.DictReader(open(one / "timeseries.csv")))
        flow = [abs(float(r["dH_ex"])) + abs(float(r["dH_budget"])) for r in rows]
        n = int(sequence.split()[0])  # loop ticks per sequence period (sequence in ms, loop 1 ms)
        window = max(sum(flow[i:i + n]) for i in range(len(flow) - n + 1))
        assert 0 < window < 0.1, window
        diff = abs(b["e_tank_final_J"] - a["e_tank_final_J"])
        assert diff <= window * d["late_reports"], (diff, window, d["late_reports"])


def test_a_sequence_period_longer_than_half_the_watchdog_is_refused(tmp_path):
    """The once-per-plan rate (100 s) needs a watchdog of two sequence periods, 200 s, beyond
    the longest watchdog (60 s): launch refuses it as `easc run --realtime` does (one rule,
    RuntimePolicy::watchdog_covers), naming the watchdog; the simulation runs it."""
    m = model(tmp_path, "100 s")
    assert_clean(run(["run", str(m), "--out", str(tmp_path / "run")], timeout=60), allowed=(0,))
    out = tmp_path / "launch"
    p = run(["launch", str(m), "--quiet", "--out", str(out)], timeout=60)
    assert_clean(p, allowed=(1,))
    assert "watchdog" in p.stderr and "two sequence periods" in p.stderr, p.stderr
    rt = run(["run", str(m), "--realtime", "--duration", "0.05", "--out", str(tmp_path / "rt")], timeout=60)
    assert_clean(rt, allowed=(2,))
    assert "two sequence periods" in rt.stderr, rt.stderr


def test_a_sequence_rate_beyond_the_range_is_refused(tmp_path):
    m = model(tmp_path, "101 s")
    out = tmp_path / "out"
    p = run(["launch", str(m), "--quiet", "--out", str(out)], timeout=30)
    assert_clean(p, allowed=(1, 2))
    assert "rates.sequence" in p.stderr and "100000" in p.stderr
    assert not out.exists()
