"""easc against an independent NumPy implementation of the use case (easc.testing)."""

import numpy as np
import pytest

import easc
from easc.testing import lockstep_reference

SUMMARY = ("budget_sent_J", "energy_exchanged_J", "e_tank_min_window_J", "e_tank_max_window_J",
           "e_tank_end_window_J", "e_tank_final_J", "final_position_error_m")


@pytest.mark.parametrize("cfg", [
    easc.ScenarioConfig.paper("ideal"),
    easc.ScenarioConfig.paper("friction"),
    easc.ScenarioConfig.paper("friction").replace(profile="minimum_jerk", control_law_kp=150.0,
                                                  control_law_kd=10.0, energy_tank_initial=0.3),
    easc.ScenarioConfig.paper("ideal").replace(plant_mass=2.5, robot_model_mass=2.0, rates_loop=2e-3,
                                               control_law_force_limit=3.0,
                                               lc_model_force_limit=3.0, start=0.2,
                                               waypoints=[(-0.4, 0.7)]),
    easc.ScenarioConfig.paper("ideal").replace(plant_damping=0.0, robot_model_damping=0.0),
], ids=["ideal", "friction", "minjerk-gains-tank", "mass-limits-period", "frictionless"])
def test_simulate_matches_numpy_reference(cfg):
    d = cfg.to_dict()
    ref = lockstep_reference(cfg, trace=True, plant_damping=[d["plant_damping"]])
    cols, s = easc.simulate(cfg)
    np.testing.assert_allclose(ref["sp"][:, 0], cols["sp"], rtol=0, atol=1e-15)
    for k in ("x", "x_model"):
        np.testing.assert_allclose(ref[k][:, 0], cols[k], rtol=0, atol=1e-12, err_msg=k)
    np.testing.assert_allclose(ref["F"][:, 0], cols["F"], rtol=1e-9, atol=1e-9)
    for k in ("dH_budget", "dH_ex", "E_tank"):
        np.testing.assert_allclose(ref[k][:, 0], cols[k], rtol=0, atol=1e-11, err_msg=k)
    for k in SUMMARY:
        assert ref[k][0] == pytest.approx(s[k], abs=1e-10), k


def test_batch_sweep_matches_numpy_reference():
    rng = np.random.default_rng(11)
    n = 300
    p = {"plant_damping": rng.uniform(0.5, 5.0, n), "plant_mass": rng.uniform(0.5, 2.0, n),
         "control_law_kp": rng.uniform(100.0, 800.0, n), "control_law_kd": rng.uniform(5.0, 60.0, n),
         "energy_tank_initial": rng.uniform(0.0, 1.0, n)}
    base = easc.ScenarioConfig.paper("friction")
    r = easc.sweep(base, p, method="batch", progress=False)
    ref = lockstep_reference(base, **p)
    for k in SUMMARY:
        np.testing.assert_allclose(r[k], ref[k], rtol=0, atol=1e-9, err_msg=k)


def test_reference_refuses_what_it_does_not_model():
    with pytest.raises(ValueError, match="lockstep"):
        lockstep_reference(easc.ScenarioConfig.paper("adapted"))
    with pytest.raises(TypeError, match="unexpected parameter"):
        lockstep_reference(easc.ScenarioConfig.paper("ideal"), rates_loop=[1e-3])
