"""The monitor example of docs/distributed.md ("A monitor"), run exactly as documented against a
real `easc launch`, and what it printed checked against the run's own outputs.

The Python block is taken from the doc itself, so the doc cannot drift from what is tested. It
imports `easc.wire`: the checkout's `python/easc/` is put first on the path together with the
installed compiled extension, so the decoder tested is this checkout's.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EASC, EXAMPLES, ROOT

zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed (scripts/test-all.sh installs it)")
pytestmark = pytest.mark.skipif(EASC is None, reason="the easc binary is not built")

DOC = ROOT / "docs" / "distributed.md"
# (model, secure, what the run must show)
RUNS = [
    ("paper-friction.yaml", False, "events"),  # the friction fault, from the sequence node
    ("paper-ideal-battery.yaml", False, "battery"),  # 10 J, efficiency 0.9
    # secured: the loop node only; the friction fault is detected with the limiter on too
    ("paper-friction-passivity.yaml", True, "limiter"),
]


def example_source() -> str:
    text = DOC.read_text()
    section = text[text.index("### A monitor (Python, eclipse-zenoh 1.10)"):]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks and "easc.wire" in blocks[0], "the monitor example is not in docs/distributed.md"
    return blocks[0]


def python_path(tmp: Path) -> str:
    """A package `easc` made of this checkout's Python files and the installed extension."""
    pkg = tmp / "pkg" / "easc"
    shutil.copytree(ROOT / "python" / "easc", pkg)
    try:
        import easc._easc as ext  # noqa: F401  (the compiled module of the installed package)

        shutil.copy(ext.__file__, pkg / Path(ext.__file__).name)
    except ImportError:
        pytest.skip("the easc Python package is not installed (pip install .)")
    return str(tmp / "pkg")


@pytest.mark.parametrize("model,secure,shows", RUNS, ids=[r[2] for r in RUNS])
def test_the_documented_monitor_follows_a_real_launch(tmp_path, model, secure, shows):
    script = tmp_path / "monitor.py"
    script.write_text(example_source())
    out = tmp_path / "run"
    cmd = [sys.executable, str(script), EASC, "launch", str(EXAMPLES / model), "--out", str(out)]
    if secure:
        cmd.append("--secure")
    env = dict(os.environ, PYTHONPATH=python_path(tmp_path))
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=110, env=env, cwd=tmp_path)
    assert p.returncode == 0, f"exit {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    seen = json.loads(p.stdout.strip().splitlines()[-1])
    summary = json.loads((out / "summary.json").read_text())
    d = summary["distributed"]

    # endpoints printed, tokens appeared for both nodes and were gone when they ended
    loop, seq = seen["nodes"]["loop"], seen["nodes"]["sequence"]
    assert loop["listen"][0].startswith("tcp/127.0.0.1:")
    assert seq["listen"] == ([] if secure else [seq["listen"][0]])
    assert (loop["user"], bool(loop["password_file"])) == (("monitor", True) if secure else (None, False))
    # a secured sequence node listens nowhere: the monitor reaches the loop node only
    reached = ["loop"] if secure else ["loop", "sequence"]
    assert seen["tokens_seen"] == [f"easc/cart/alive/{r}" for r in reached]
    assert seen["tokens_left"] == []
    # JSON samples arrive only with events received live
    assert seen["encodings"] == (["application/json"] if seen["events_live"] else []) + [
        "application/octet-stream;easc.wire.up.v3"]

    # every state report decoded; ticks increase; the ledger ends at what the sequence sent
    ticks = seen["ticks"]
    assert len(ticks) > 2000 and ticks == sorted(set(ticks)), len(ticks)
    last = seen["last"]
    assert last["down_epoch"] == d["epoch"]
    assert last["credited_aj"] == int(d["sent_credit_aj"])
    if shows != "limiter":  # the limiter holds the cart back where the tank is empty
        assert abs(last["position"][0] - 1.0) < 0.02

    # the events as they happened are the summary's (the friction fault), in order
    # friction, with or without the limiter: a fault; the battery run: none
    assert bool(summary["events"]) == (shows != "battery"), summary["events"]
    assert secure or [(e["index"], e["t_s"], e["kind"], e["signal"]) for e in seen["events"]] == [
        (i, e["t_s"], e["kind"], e["signal"]) for i, e in enumerate(summary["events"])
    ]
    assert all(e["kind"] == "fault" for e in seen["events"])
    # what arrived on P/events is the summary's too, and every event raised after the monitor
    # reached the sequence node (the plan index when its token came + 100 ms) arrived there
    live = seen["events_live"]
    assert live == seen["events"][: len(live)] or not live
    for e in live:
        assert e == dict(summary["events"][e["index"]], index=e["index"], magnitude=e["magnitude"])
    if secure:
        assert live == []
    else:
        # subscribed once both tokens came: at the plan index of the last state then (or the
        # first state it received) + 300 ms (a declaration takes its time on a loaded machine)
        first = seen["first"]["applied_seq"] or 0
        joined = max(seen["joined_at"]["easc/cart/alive/sequence"] or 0, first) * 1e-3 + 0.3
        late = [e for e in seen["events"] if e["t_s"] > joined]
        assert all(e in live for e in late), (joined, live, late)

    # statuses of both nodes, polled during the run
    by_role = {"loop": [], "sequence": []}
    for s in seen["statuses"]:
        by_role[s["role"]].append(s)
    assert [r for r in reached if by_role[r]] == reached, seen["statuses"][:3]
    for role, docs in by_role.items():
        for s in docs:
            assert (s["wire_version"], s["port"], s["dof"], s["key_prefix"]) == (3, "force_position", 1, "easc/cart")
            assert s["state"] in ("waiting", "running", "finished"), s
        t = [s["tick"] for s in docs]
        assert t == sorted(t), f"{role} status went back in time"
    loops = by_role["loop"]
    assert loops[-1]["session_id"] == last_loop_session(out)
    running = [s for s in loops if s["state"] == "running"]
    assert running, "the loop was seen running"
    for s in loops:
        lim = s["limiter"]
        if shows == "limiter":
            assert lim is not None and lim["floor_J"] == 0.0 and lim["withheld_J"] >= 0.0
        else:
            assert lim is None
        assert (s["battery_J"] is not None) == (shows == "battery") and s["events"] is None
    # 3x friction: the limiter acts, its figures only grow, and the tank never goes below the floor
    if shows == "limiter":
        lim_ticks = [s["limiter"]["ticks"] for s in loops]
        assert lim_ticks == sorted(lim_ticks) and lim_ticks[-1] > 0, lim_ticks
        assert all(s["E_tank_J"] >= 0.0 for s in loops)
    # a status agrees bit for bit with the state report of its tick
    by_tick = seen["states_by_tick"]
    matched = [s for s in running if str(s["tick"]) in by_tick]
    assert matched, "no status tick among the state reports"
    for s in matched:
        assert s["E_tank_J"] == by_tick[str(s["tick"])][0], s
    if shows == "battery":
        check_battery(loops, by_tick)
    # the sequence node's status carries the detector's events so far
    seqs = by_role["sequence"]
    if secure:
        assert seqs == []
        return
    assert all(s["battery_J"] is None and s["limiter"] is None for s in seqs)
    n_events = [len(s["events"]) for s in seqs]
    assert n_events == sorted(n_events) and n_events[-1] <= len(summary["events"])
    assert seqs[-1]["session_id"] == d["epoch"]


def check_battery(loops, by_tick, initial=10.0, efficiency=0.9):
    """The battery's charge in each status = initial - sum drawn + efficiency * sum returned over
    the ticks up to it, from the decoded state reports (the examples' 20 J account never
    empties or fills, so no shortfall or spill)."""
    ticks = sorted(int(t) for t in by_tick)
    assert ticks == list(range(ticks[0], ticks[-1] + 1)), "a state report is missing"
    # the monitor may join after the plan started: charges relative to the first status seen,
    # which must be the initial charge if it was seen before any energy moved
    change, at = {}, 0.0
    for t in ticks:
        dh = by_tick[str(t)][1]
        at += -dh if dh >= 0 else efficiency * -dh
        change[t] = at
    checked = [s for s in loops if s["tick"] in change and s["state"] in ("running", "finished")]
    assert len(checked) > 5, len(checked)
    s0 = checked[0]
    assert 0.0 < s0["battery_J"] <= initial
    if change[s0["tick"]] == 0.0:
        assert s0["battery_J"] == initial
    for s in checked:
        want = s0["battery_J"] + change[s["tick"]] - change[s0["tick"]]
        assert abs(s["battery_J"] - want) < 1e-9, (s["tick"], s["battery_J"], want)
    assert checked[-1]["battery_J"] < initial - 0.1  # it did draw


def last_loop_session(out: Path) -> int:
    return json.loads((out / "loop.json").read_text())["session_id"]
