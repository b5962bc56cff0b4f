"""Whole runs from Python: the paper's claims, and three independent ways to run a scenario
(`simulate`, `System.step`, `Controller` + a plant) agreeing bit for bit."""

import math

import numpy as np
import pytest

import easc
from easc.testing import closed_loop, plant_of, tank_balance_error


@pytest.fixture(scope="module")
def paper():
    return {w: easc.simulate(easc.ScenarioConfig.paper(w)) for w in ("ideal", "friction", "adapted")}


def test_columns_and_shapes(paper):
    cols, summary = paper["ideal"]
    assert list(cols) == easc.COLUMNS
    n = easc.ScenarioConfig.paper("ideal").ticks
    assert n == 3001
    for k, v in cols.items():
        assert v.shape == (n,), k
    assert cols["in_window"].dtype == bool
    np.testing.assert_allclose(cols["t"], np.arange(n) * 1e-3, rtol=0, atol=1e-12)
    assert summary["ticks"] == n


def test_ideal_tank_stays_at_zero_then_rises(paper):
    cols, s = paper["ideal"]
    w = cols["in_window"]
    # model = reality: every tick's budget equals the work done, to rounding
    assert np.max(np.abs(cols["E_tank"][w])) < 1e-9
    assert s["energy_returned_after_window_J"] > 0.3
    assert cols["E_tank"][-1] == pytest.approx(s["e_tank_final_J"])
    assert np.max(np.abs(cols["x"] - cols["x_model"])) < 1e-12


def test_friction_tank_negative_and_robot_lags(paper):
    cols, s = paper["friction"]
    assert s["fraction_negative_window"] > 0.5
    assert s["e_tank_min_window_J"] < -1.0
    w = cols["in_window"]
    lag = cols["x_model"][w] - cols["x"][w]
    assert np.mean(lag[len(lag) // 4:] > 0) > 0.9


def test_adapted_tank_non_negative_goal_later_less_energy(paper):
    cols, s = paper["adapted"]
    _, sf = paper["friction"]
    assert s["e_tank_min_window_J"] >= 0.0
    assert s["goal_reached_s"] is not None and s["goal_reached_s"] > sf["goal_reached_s"]
    assert s["energy_exchanged_J"] < sf["energy_exchanged_J"]
    assert np.min(cols["rate"]) < 1.0


@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_tank_equals_initial_plus_budget_minus_exchanged(paper, which):
    cols, s = paper[which]
    assert tank_balance_error(cols) < 1e-12
    assert s["budget_sent_J"] == pytest.approx(math.fsum(cols["dH_budget"]), abs=1e-12)
    assert s["energy_exchanged_J"] == pytest.approx(math.fsum(cols["dH_ex"]), abs=1e-12)


@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_system_step_equals_simulate(paper, which):
    cols, _ = paper[which]
    sys = easc.System(easc.ScenarioConfig.paper(which))
    assert sys.total_ticks == len(cols["t"])
    recs = [sys.step() for _ in range(200)]
    for k, attr in [("t", "t"), ("sp", "sp"), ("x", "x"), ("F", "F"), ("E_tank", "E_tank"),
                    ("dH_budget", "dH_budget"), ("dH_ex", "dH_ex"), ("rate", "rate")]:
        assert [getattr(r, attr) for r in recs] == cols[k][:200].tolist(), k
    rest = sys.run()
    assert np.array_equal(rest["E_tank"], cols["E_tank"][200:])
    assert sys.ticks == sys.total_ticks


@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_controller_with_python_loop_equals_simulate(paper, which):
    cfg = easc.ScenarioConfig.paper(which)
    cols, _ = paper[which]
    py = closed_loop(cfg)
    for k in ("sp", "x", "x_model", "F", "dH_budget", "dH_ex", "E_tank", "E_pot", "rate"):
        assert np.array_equal(py[k], cols[k]), k


def test_custom_python_plant_closed_form():
    """A plant written in Python (frictionless mass, exact ZOH) gives the same loop as the Rust
    mass-damper with b = 0 up to rounding: x+ = x + T v + T^2 F/(2m), v+ = v + T F/m."""

    class Mass:
        def __init__(self, m, T):
            self.m, self.T, self.x, self.v = m, T, 0.0, 0.0

        def step(self, f):
            self.x += self.T * self.v + self.T ** 2 * f / (2 * self.m)
            self.v += self.T * f / self.m
            return self.x

    cfg = easc.ScenarioConfig.paper("ideal").replace(plant_damping=0.0)
    py = closed_loop(cfg, Mass(1.0, cfg.period))
    rust, _ = easc.simulate(cfg)
    np.testing.assert_allclose(py["x"], rust["x"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(py["E_tank"], rust["E_tank"], rtol=0, atol=1e-9)


def test_two_dof_is_two_independent_copies():
    one, s1 = easc.simulate(easc.ScenarioConfig.paper("friction"))
    cfg2 = easc.ScenarioConfig(dof=2, **{
        k: v for k, v in easc.ScenarioConfig.paper("friction").to_dict().items()
        if k not in ("dof", "waypoints")})
    two, s2 = easc.simulate(cfg2.replace(waypoints=[([1.0, 1.0], 1.0)]))
    assert two["x"].shape == (len(one["t"]), 2)
    for i in range(2):
        np.testing.assert_array_equal(two["x"][:, i], one["x"])
        np.testing.assert_array_equal(two["F"][:, i], one["F"])
    # energies add over DOF (rounding only)
    np.testing.assert_allclose(two["dH_ex"], 2 * one["dH_ex"], rtol=1e-12, atol=1e-15)
    assert s2["budget_sent_J"] == pytest.approx(2 * s1["budget_sent_J"], rel=1e-12)


def test_config_round_trip_and_replace():
    cfg = easc.ScenarioConfig.paper("adapted")
    d = cfg.to_dict()
    assert easc.ScenarioConfig(**d) == cfg
    c2 = cfg.replace(plant_damping=2.0, name="b2")
    assert c2.to_dict()["plant_damping"] == 2.0 and c2.name == "b2"
    assert cfg.to_dict()["plant_damping"] == 3.0  # the original is unchanged
    assert easc.ScenarioConfig(plant_mass=[1.0, 2.0, 3.0]).dof == 3


def test_environment_wall_stops_robot():
    cfg = easc.ScenarioConfig(environment={"position": 0.5, "stiffness": 1e5, "damping": 50.0},
                              duration=2.0)
    cols, _ = easc.simulate(cfg)
    assert cols["x"].max() < 0.52
    assert cols["sp"].max() == pytest.approx(1.0)


def test_config_pickles_and_copies():
    import copy
    import pickle

    cfg = easc.ScenarioConfig(dof=2, plant_damping=[1.0, 2.5], adaptation="tank_servo",
                              budget="preview", name="p")
    for c in (pickle.loads(pickle.dumps(cfg)), copy.copy(cfg), copy.deepcopy(cfg)):
        assert c == cfg and c is not cfg
