"""Sweeps run in Rust in parallel equal one-by-one runs."""

import numpy as np
import pytest

import easc


def test_sweep_equals_individual_runs():
    base = easc.ScenarioConfig.paper("friction")
    b = np.random.default_rng(7).uniform(0.5, 5.0, 12)
    r = easc.sweep(base, {"plant_damping": b}, method="system", progress=False)
    np.testing.assert_array_equal(r["plant_damping"], b)
    for i, bi in enumerate(b):
        _, s = easc.simulate(base.replace(plant_damping=float(bi)))
        for k, v in s.items():
            if k in ("events", "events_overflow"):
                continue  # the detector's event list: not a sweep column
            if v is None:
                assert np.isnan(r[k][i])
            else:
                assert r[k][i] == v, (k, i)
    assert r.meta["ticks_total"] == 12 * base.ticks


def test_grid_and_threads_agree():
    base = easc.ScenarioConfig.paper("adapted").replace(duration=2.0)
    p = {"plant_damping": [1.0, 2.0, 3.0], "control_law_kp": [200.0, 400.0], "rates_loop": [1e-3, 2e-3]}
    r1 = easc.sweep(base, p, grid=True, threads=1, progress=False)
    r2 = easc.sweep(base, p, grid=True, threads=2, progress=False)
    assert r1["plant_damping"].shape == (12,)
    for k in ("e_tank_min_window_J", "energy_exchanged_J", "ticks"):
        np.testing.assert_array_equal(r1[k], r2[k])
    # the period changes the tick count: duration/period + 1
    np.testing.assert_array_equal(r1["ticks"], np.round(2.0 / r1["rates_loop"]).astype(int) + 1)


def test_friction_sweep_monotone():
    b = np.linspace(0.5, 5.0, 50)
    r = easc.sweep(easc.ScenarioConfig.paper("friction"), {"plant_damping": b}, progress=False)
    # below the model's friction (1 Ns/m) the robot needs less than budgeted: the tank stays
    # near zero (its minimum is a start-up transient); above it the minimum falls with friction
    low, high = b < 1.0, b > 1.1
    assert np.all(np.abs(r["e_tank_min_window_J"][low]) < 1e-3)
    assert np.all(np.diff(r["e_tank_min_window_J"][high]) < 0)
    assert np.all(np.diff(r["energy_exchanged_J"]) > 0)
    # the budget does not depend on the real friction (it comes from the model)
    assert np.ptp(r["budget_sent_J"]) == 0.0


def test_progress_callback_and_bar(capsys):
    seen = []
    easc.sweep(easc.ScenarioConfig.paper("ideal"), {"plant_damping": np.ones(40)},
               progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1] == (40, 40)
    assert all(a <= b for (a, _), (b, _) in zip(seen, seen[1:]))
    easc.sweep(easc.ScenarioConfig.paper("ideal"), {"plant_damping": np.ones(4)}, progress=True)


def test_progress_exception_stops_sweep():
    def boom(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        easc.sweep(easc.ScenarioConfig.paper("ideal"), {"plant_damping": np.ones(400)},
                   progress=boom)


def test_grid_helper():
    g = easc.grid({"a": [1, 2], "b": [3, 4, 5]})
    assert g["a"].tolist() == [1, 1, 1, 2, 2, 2] and g["b"].tolist() == [3, 4, 5, 3, 4, 5]


def test_batch_kernel_agrees_with_full_system():
    base = easc.ScenarioConfig.paper("friction")
    p = {"plant_damping": np.random.default_rng(3).uniform(0.5, 5.0, 37),
         "control_law_kp": np.random.default_rng(4).uniform(100.0, 800.0, 37)}
    rb = easc.sweep(base, p, method="batch", progress=False)
    rs = easc.sweep(base, p, method="system", progress=False)
    assert rb.meta["method"] == "batch" and rs.meta["method"] == "system"
    for k in ("budget_sent_J", "energy_exchanged_J", "e_tank_min_window_J", "e_tank_max_window_J",
              "e_tank_end_window_J", "e_tank_final_J", "energy_returned_after_window_J",
              "final_position_error_m"):
        np.testing.assert_allclose(rb[k], rs[k], rtol=0, atol=1e-9, err_msg=k)
    np.testing.assert_array_equal(rb["ticks"], rs["ticks"])
    assert rb.meta["ticks_total"] == rs.meta["ticks_total"] == 37 * base.ticks
    assert rb.meta["kernel_s"] > 0


def test_auto_method_choice_and_batch_refusals():
    b = {"plant_damping": [1.0, 2.0]}
    assert easc.sweep(easc.ScenarioConfig.paper("friction"), b, progress=False).meta["method"] == "batch"
    assert easc.sweep(easc.ScenarioConfig.paper("adapted"), b, progress=False).meta["method"] == "system"
    assert easc.sweep(easc.ScenarioConfig.paper("friction"), {"rates_loop": [1e-3, 2e-3]},
                      progress=False).meta["method"] == "system"
    with pytest.raises(ValueError, match="lockstep budget without adaptation"):
        easc.sweep(easc.ScenarioConfig.paper("adapted"), b, method="batch", progress=False)
    with pytest.raises(ValueError, match="1-DOF"):
        easc.sweep(easc.ScenarioConfig(dof=2), b, method="batch", progress=False)
    with pytest.raises(ValueError, match="method"):
        easc.sweep(easc.ScenarioConfig.paper("ideal"), b, method="gpu", progress=False)


def test_batch_sweep_names_invalid_scenario():
    with pytest.raises(ValueError, match=r"scenario 2 \(plant_mass=-1\).*plant.mass"):
        easc.sweep(easc.ScenarioConfig.paper("friction"), {"plant_mass": [1.0, 2.0, -1.0]},
                   method="batch", progress=False)


def test_large_batch_sweep_many_chunks_in_order():
    b = np.linspace(0.5, 5.0, 5000)
    base = easc.ScenarioConfig.paper("friction").replace(duration=1.2)
    r = easc.sweep(base, {"plant_damping": b}, method="batch", progress=False)
    # spot-check rows from several chunks against single runs (order preserved)
    for i in (0, 2047, 2048, 4999):
        _, s = easc.simulate(base.replace(plant_damping=float(b[i])))
        assert abs(r["e_tank_min_window_J"][i] - s["e_tank_min_window_J"]) < 1e-9
