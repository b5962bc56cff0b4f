"""The detector with the passivity limiter on, from Python (docs/detection.md, "With the
passivity limiter"; docs/python.md): `simulate` of the paper's friction scenario with
`passivity_floor=0` reports the fault, the ideal one nothing, and a `Controller` stepped by
hand carries the balance in its `Up` (`e_balance` = `e_tank` less the summary's
`passivity_unpaid_J` at the end; `e_tank` itself without the limiter)."""

from __future__ import annotations

import pytest

easc = pytest.importorskip("easc", reason="the easc Python package is not installed")
if not hasattr(easc._easc.Up, "e_balance"):
    pytest.skip("the installed easc predates Up.e_balance", allow_module_level=True)


def test_simulate_reports_the_friction_fault_with_the_limiter_on():
    cols, s = easc.simulate(easc.ScenarioConfig.paper("friction").replace(passivity_floor=0.0))
    assert cols["E_tank"].min() >= 0.0
    assert [(e["kind"], e["signal"]) for e in s["events"]] == [("fault", "power"), ("fault", "energy")]
    assert s["events"][0]["t_s"] <= 0.1
    assert s["passivity_unpaid_J"] > 10 * s["preview_budget_J"]
    _, ideal = easc.simulate(easc.ScenarioConfig.paper("ideal").replace(passivity_floor=0.0))
    assert ideal["events"] == [] and ideal["passivity_limited_ticks"] > 500
    assert ideal["passivity_unpaid_J"] < 1e-5


@pytest.mark.parametrize("floor", [None, 0.0])
def test_the_controllers_up_carries_the_balance(floor):
    from easc.testing import plant_of

    cfg = easc.ScenarioConfig.paper("friction")
    if floor is not None:
        cfg = cfg.replace(passivity_floor=floor)
    ctl = easc.Controller(cfg)
    robot = plant_of(cfg)
    x = robot.position
    for _ in range(cfg.ticks):
        x = robot.step(ctl.step(x, robot.velocity))
        up = ctl.up
        assert up.e_balance <= up.e_tank
        if floor is None:
            assert up.e_balance == up.e_tank
    s = ctl.summary(robot.velocity)
    assert up.to_dict()["e_balance"] == up.e_balance
    if floor is not None:
        assert up.e_tank - up.e_balance == pytest.approx(s["passivity_unpaid_J"], rel=1e-12)
        assert s["events"] and s["events"][0]["kind"] == "fault"
