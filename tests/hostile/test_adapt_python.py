"""The guaranteed adaptation through the Python API: the dict form names the policy, its fields
are checked like the model's, and a run holds the tank within 1 % of the budget where the paper's
servo does not. Skipped when the installed easc predates the policy."""

import pytest

easc = pytest.importorskip("easc", reason="the easc Python package is not installed")
try:
    easc.ScenarioConfig.paper("adapted").replace(adaptation="guaranteed")
except ValueError:
    pytest.skip("the installed easc predates adaptation 'guaranteed'", allow_module_level=True)


def _cart(adaptation, rho=3.0, v=3.0):
    cfg = easc.ScenarioConfig.paper("adapted").replace(
        adaptation=adaptation, plant_damping=rho, duration=3.0 + 1.5 * rho,
        waypoints=[(v, 1.0)], rates_sequence=0.01,
    )
    return easc.simulate(cfg)[1]


def _min_share(s):
    return min(s["e_tank_min_window_J"], s["e_tank_min_after_J"]) / s["preview_budget_J"]


def test_guaranteed_holds_where_the_servo_fails():
    servo = _cart({"band": 0.05, "floor": 0.0, "min_rate": 0.05, "slew": 20.0})
    law = _cart({"policy": "guaranteed", "floor": 0.0, "min_rate": 0.05})
    assert _min_share(servo) < -0.05
    assert _min_share(law) >= -0.01
    assert law["goal_reached_s"] is not None and law["goal_reached_s"] < 1.5 + 1.2 * 3.0


def test_dict_fields_follow_the_policy():
    cfg = easc.ScenarioConfig.paper("adapted").replace(
        adaptation={"policy": "guaranteed", "loss_bound": 4.0})
    assert cfg.to_dict()["adaptation"] == {
        "policy": "guaranteed", "floor": 0.0, "min_rate": 0.05, "slew": 20.0,
        "loss_bound": 4.0, "evidence": 0.001, "margin": 0.1,
    }
    # the same dict builds the same configuration (round trip)
    again = easc.ScenarioConfig.paper("adapted").replace(adaptation=cfg.to_dict()["adaptation"])
    assert again.to_dict() == cfg.to_dict()
    with pytest.raises(TypeError, match="band"):
        easc.ScenarioConfig.paper("adapted").replace(adaptation={"policy": "guaranteed", "band": 1.0})
    with pytest.raises(ValueError, match="loss_bound"):
        easc.simulate(easc.ScenarioConfig.paper("adapted").replace(
            adaptation={"policy": "guaranteed", "loss_bound": 0.5}))
