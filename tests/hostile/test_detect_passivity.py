"""The fault/contact detector with the loop layer's passivity limiter on (docs/detection.md,
"With the passivity limiter"), read back from `easc run` and `easc launch` outputs.

The limiter keeps E_tank at its floor, so the tank alone no longer shows a fault; the loop
layer counts the energy it withheld that the tank could not have paid and the detector watches
E_tank less that count. This file recomputes that count and the detector's four alarms from
the CSV alone (`limited`, `withheld`, `E_tank`, `dH_ex`, `in_window`) and the model's
uncertainty, with the closed-form thresholds of docs/detection.md, and compares the events
with summary.json:

- examples/paper-friction-passivity.yaml (3x friction, limiter on): faults, power then energy,
  the first within 0.1 s, at the recomputed times and magnitudes;
- the ideal run with the limiter on: the limiter acts in most ticks and nothing is reported;
- examples/detect-contact.yaml with the limiter on: a contact within 30 ms of the wall;
- a setpoint the plan did not pay for (the cart starts 0.3 m from where the plan and its model
  start): a fault at the first ticks, as without the limiter;
- `easc launch` of the friction case (two processes over Zenoh): the same faults.
"""

from __future__ import annotations

import csv
import json

from conftest import EXAMPLES, ROOT, assert_clean, run

TANK = """          tank:
            kind: energy_tank
            params: { initial: 0 J }
"""
LIMIT = """      limit:
        kind: passivity
        params: { floor: 0 J }
"""
# the first fault of the friction case must come within this delay of the fault (there from
# t = 0); without the limiter the first event comes at 0.085 s
FIRST_FAULT_S = 0.1


def with_limiter(tmp_path, stem: str, extra=None):
    src = (EXAMPLES / f"{stem}.yaml").read_text()
    assert src.count(TANK) == 1 and "kind: passivity" not in src
    src = src.replace(TANK, TANK + LIMIT)
    if extra:
        src = extra(src)
    p = tmp_path / f"{stem}-passivity.yaml"
    p.write_text(src)
    return p


def easc_run(model, out, cmd="run"):
    args = [cmd, str(model), "--out", str(out)] + (["--quiet"] if cmd == "launch" else [])
    assert_clean(run(args, cwd=str(ROOT), timeout=120), allowed=(0,))
    rows = list(csv.DictReader(open(out / "timeseries.csv")))
    return rows, json.load(open(out / "summary.json"))


def reference_events(rows, summary):
    """The detector of docs/detection.md, on the balance E_tank - unpaid, from the CSV."""
    f, p = summary["figures"], summary["parameters"]
    u = p["easc"]["detector"]["uncertainty"]
    floor = f["passivity_floor_J"]
    period = p["rates"]["loop"]
    budget, duration = abs(f["preview_budget_J"]), p["easc"]["setpoint_computing"]["waypoints"][0]["duration"]
    et = max(u * budget, 1e-3)
    pt0 = max(u * budget / duration, 1e-3)
    a = min(period / max(5 * period, 0.02), 1.0)
    rate = power = unpaid = 0.0
    last, prev, active, events = None, None, {}, []
    for r in rows:
        e = float(r["E_tank"])
        if prev is not None and int(prev["limited"]):
            # what the last tick withheld beyond what the tank holds now
            unpaid += max(0.0, float(prev["withheld"]) - (e - floor))
        prev = r
        level = e - unpaid
        if last is not None:
            rate += a * ((level - last) / period - rate)
            power += a * (float(r["dH_ex"]) / period - power)
        last = level
        if not int(r["in_window"]):
            continue  # the detector watches the budget window; the count goes on
        t = round(float(r["t"]) / period) * period
        pt = pt0 + u * abs(power)
        for kind, signal, value, th in (("fault", "energy", -level, et), ("fault", "power", -rate, pt),
                                        ("contact", "energy", level, et), ("contact", "power", rate, pt)):
            key = (kind, signal)
            if key not in active:
                if value > th:
                    active[key] = len(events)
                    events.append({"t_s": t, "kind": kind, "signal": signal, "magnitude": value})
            else:
                ev = events[active[key]]
                ev["magnitude"] = max(ev["magnitude"], value)
                if value < 0.5 * th:
                    del active[key]
    return events, unpaid


def same_events(got, want, dt=1.5e-3, rel=1e-6):
    assert [(e["kind"], e["signal"]) for e in got] == [(e["kind"], e["signal"]) for e in want], (got, want)
    for g, w in zip(got, want):
        assert abs(g["t_s"] - w["t_s"]) <= dt, (g, w)
        assert abs(g["magnitude"] - w["magnitude"]) <= rel * abs(w["magnitude"]), (g, w)


def test_the_friction_fault_is_reported_with_the_limiter_on(easc_bin, tmp_path):
    rows, s = easc_run(EXAMPLES / "paper-friction-passivity.yaml", tmp_path / "fp")
    # the limiter holds the tank at its floor in every tick: the tank alone shows nothing
    assert min(float(r["E_tank"]) for r in rows) >= 0.0
    ev = s["events"]
    assert [(e["kind"], e["signal"]) for e in ev] == [("fault", "power"), ("fault", "energy")], ev
    assert ev[0]["t_s"] <= FIRST_FAULT_S, ev
    want, unpaid = reference_events(rows, s)
    same_events(ev, want)
    # the count the CSV gives is the summary's, and far beyond the plan's budget
    assert abs(unpaid - s["figures"]["passivity_unpaid_J"]) <= 1e-6 * unpaid
    assert unpaid > 10 * s["figures"]["preview_budget_J"]
    # the energy event's magnitude is the deepest balance below the start in the window
    assert ev[1]["magnitude"] > 2.03  # more than the unlimited tank's own deficit


def test_the_ideal_run_with_the_limiter_reports_nothing(easc_bin, tmp_path):
    rows, s = easc_run(with_limiter(tmp_path, "paper-ideal"), tmp_path / "ip")
    f = s["figures"]
    # the floor is the initial tank: each tick's debit waits for its budget, so the limiter
    # acts in most of the window, and what it withholds the tank pays at the next tick
    assert f["passivity_limited_ticks"] > 500, f
    assert f["passivity_unpaid_J"] < 1e-5, f
    assert s["events"] == []
    assert reference_events(rows, s)[0] == []
    assert f["final_position_error_m"] < 1e-3


def test_a_wall_contact_with_the_limiter_on_is_reported(easc_bin, tmp_path):
    rows, s = easc_run(with_limiter(tmp_path, "detect-contact"), tmp_path / "cp")
    assert s["figures"]["passivity_limited_ticks"] > 0
    wall = next(float(r["t"]) for r in rows if float(r["x"]) >= 0.6)
    assert all(e["t_s"] > wall for e in s["events"]), (wall, s["events"])
    contacts = [e for e in s["events"] if e["kind"] == "contact"]
    assert contacts and contacts[0]["t_s"] - wall <= 0.03, (wall, s["events"])
    same_events(s["events"], reference_events(rows, s)[0])


def test_a_setpoint_the_plan_did_not_pay_for_is_a_fault(easc_bin, tmp_path):
    def displaced(src):
        cart = "    params: { mass: 1 kg, damping: 1 N*s/m }\n\nconnections"
        assert src.count(cart) == 1
        return src.replace(cart, "    params: { mass: 1 kg, damping: 1 N*s/m, position: 0.3 m }\n\nconnections")

    rows, s = easc_run(with_limiter(tmp_path, "paper-ideal", displaced), tmp_path / "jump")
    assert float(rows[0]["x"]) == 0.3 and float(rows[0]["sp"]) == 0.0
    assert min(float(r["E_tank"]) for r in rows) >= 0.0
    first = s["events"][0]
    assert (first["kind"], first["signal"]) == ("fault", "power") and first["t_s"] <= 0.002, s["events"]
    same_events(s["events"], reference_events(rows, s)[0])


def test_launch_reports_the_friction_fault_with_the_limiter_on(easc_bin, tmp_path):
    model = EXAMPLES / "paper-friction-passivity.yaml"
    _, one = easc_run(model, tmp_path / "run")
    _, two = easc_run(model, tmp_path / "launch", cmd="launch")
    assert two["distributed"]["credited_equals_sent"] is True
    ev = two["events"]
    assert [(e["kind"], e["signal"]) for e in ev] == [(e["kind"], e["signal"]) for e in one["events"]], ev
    assert ev[0]["t_s"] <= FIRST_FAULT_S, ev
    if two["distributed"]["late_reports"] == 0:
        # the same up messages in the same order, the count carried exactly: the same events,
        # bit for bit
        assert ev == one["events"]
    else:
        same_events(ev, one["events"], dt=5e-3, rel=0.05)
