"""The detector's events and `easc.plan` through the Python API (docs/detection.md,
docs/plan.md): the same claims as the CLI, read from the Python results; bad input raises a
ValueError naming the limit."""

from __future__ import annotations

import json

import pytest

from conftest import EXAMPLES, run

easc = pytest.importorskip("easc", reason="the easc Python package is not installed")
if not hasattr(easc, "plan"):
    pytest.skip("the installed easc predates easc.plan", allow_module_level=True)


def test_simulate_reports_the_friction_fault_and_no_event_for_the_ideal_cart():
    _, ideal = easc.simulate(easc.load_model(EXAMPLES / "paper-ideal.yaml").scenario)
    assert ideal["events"] == [] and ideal["events_overflow"] == 0
    _, friction = easc.simulate(easc.load_model(EXAMPLES / "paper-friction.yaml").scenario)
    kinds = {(e["kind"], e["signal"]) for e in friction["events"]}
    assert kinds == {("fault", "power"), ("fault", "energy")}
    energy = next(e for e in friction["events"] if e["signal"] == "energy")
    # the energy fault's magnitude is the deepest deficit of the tank in the window
    assert energy["magnitude"] == pytest.approx(-friction["e_tank_min_window_J"], rel=1e-12)


def test_plan_matches_the_cli_report(easc_bin, tmp_path):
    out = tmp_path / "plan.json"
    p = run(["plan", EXAMPLES / "plan-nogo.yaml", "--max-speed", "--json", out])
    assert p.returncode == 1
    cli = json.loads(out.read_text())
    py = easc.plan(EXAMPLES / "plan-nogo.yaml", max_speed=True)
    assert py == cli
    assert py["go"] is False and py["violations"][0]["limit"] == "body_region:hand"


@pytest.mark.parametrize("speed", [0.0, float("nan"), 1e9])
def test_plan_refuses_a_bad_speed(speed):
    with pytest.raises(ValueError, match="speed"):
        easc.plan(EXAMPLES / "plan-go.yaml", speed=speed)


def test_plan_refuses_a_bad_limit_by_name(tmp_path):
    text = (EXAMPLES / "plan-go.yaml").read_text().replace("battery: 10 J", "battery: -10 J")
    m = tmp_path / "m.yaml"
    m.write_text(text)
    with pytest.raises(ValueError, match="safety.battery"):
        easc.plan(m)
