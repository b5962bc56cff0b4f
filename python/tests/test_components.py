"""Single components against their closed forms."""

import math

import numpy as np
import pytest

import easc
from easc.testing import drive_sampler, run_tank


def test_tank_ledger():
    t = easc.EnergyTank(0.5)
    assert t.update(0.25, 0.125) == 0.625
    assert t.credit(1.0) == 1.625
    assert t.debit(0.625) == 1.0
    assert (t.initial, t.credited, t.debited) == (0.5, 1.25, 0.75)
    assert t.level_attojoules == 10**18
    t.reset()
    assert t.level == 0.5 and t.credited == 0.0


def test_tank_exact_over_many_ticks():
    # 0.1 J is not representable in binary; a float accumulator drifts, the ledger does not
    t = easc.EnergyTank(0.0)
    for _ in range(100_000):
        t.update(0.1, 0.0)
    assert t.level_attojoules == 100_000 * 10**17
    assert t.level == 10_000.0


def test_sampler_force_position_closed_form():
    f = np.array([1.0, -2.0, 3.0, 0.5])
    x = np.array([0.1, 0.3, 0.2, 0.2])
    dh = drive_sampler(f, x, initial_feedback=0.0)
    ref = f * np.diff(np.concatenate([[0.0], x]))
    np.testing.assert_allclose(dh, ref, rtol=0, atol=1e-15)


def test_sampler_velocity_momentum_closed_form():
    # held velocity v over a momentum change dp: dH = v . dp
    s = easc.EnergySampler([0.0, 1.0], "velocity_momentum")
    assert s.causality == "velocity_momentum"
    assert s.sample([2.0, 3.0], [0.5, 2.0]) == pytest.approx(2.0 * 0.5 + 3.0 * 1.0)
    assert s.previous_feedback == [0.5, 2.0]


def test_sampler_on_constant_force_equals_work_and_kinetic_energy():
    """A frictionless mass pushed by a held force: Σ F Δx = ΔE_kin exactly (ZOH)."""
    m, T, F = 2.0, 1e-2, 3.0
    md = easc.MassDamper(m, 0.0, T)
    s = easc.EnergySampler(0.0)
    work = 0.0
    for _ in range(500):
        x = md.step(F)
        work += s.sample(F, x)
    assert work == pytest.approx(md.kinetic_energy, rel=1e-9)
    assert md.kinetic_energy == pytest.approx(0.5 * m * (F * 500 * T / m) ** 2, rel=1e-12)


def test_mass_damper_exact_zoh_closed_form():
    m, b, T, F = 1.5, 2.0, 1e-3, 4.0
    md = easc.MassDamper(m, b, T)
    n = 1234
    for _ in range(n):
        md.step(F)
    t = n * T
    a = b / m
    v = F / b * (1 - math.exp(-a * t))
    x = F / b * (t - (1 - math.exp(-a * t)) / a)
    assert md.velocity == pytest.approx(v, rel=1e-10)
    assert md.position == pytest.approx(x, rel=1e-10)
    assert md.momentum == pytest.approx(m * v, rel=1e-10)


def test_mass_damper_energy_balance():
    """Energy in (Σ F Δx) = ΔE_kin + friction loss ∫ b v² dt (trapezoid, O(T²))."""
    m, b, T = 1.0, 3.0, 1e-4
    md = easc.MassDamper(m, b, T)
    s = easc.EnergySampler(0.0)
    work, loss, v_prev = 0.0, 0.0, 0.0
    for k in range(20_000):
        F = 5.0 * math.sin(2 * math.pi * k * T)
        x = md.step(F)
        work += s.sample(F, x)
        v = md.velocity
        loss += b * 0.5 * (v_prev**2 + v**2) * T
        v_prev = v
    assert work == pytest.approx(md.kinetic_energy + loss, rel=1e-4)


def test_pid_closed_form():
    kp, ki, kd, T = 400.0, 1000.0, 40.0, 1e-3
    p = easc.Pid(kp, ki, kd, T)
    e0, e1 = 0.01, 0.02
    assert p.step(e0, 0.0) == pytest.approx(kp * e0 + ki * T * e0)           # no D at tick 0
    assert p.step(e1, 0.0) == pytest.approx(kp * e1 + ki * T * (e0 + e1) + kd * (e1 - e0) / T)
    assert p.potential_energy() == pytest.approx(0.5 * kp * e1**2)
    assert p.error == pytest.approx(e1)
    assert p.integral == pytest.approx(T * (e0 + e1))


def test_pid_force_limit_and_vector():
    p = easc.Pid([100.0, 10.0], 0.0, 0.0, 1e-3, force_limit=5.0)
    assert p.step([1.0, 0.1], [0.0, 0.0]) == [5.0, pytest.approx(1.0)]


def test_loop_controller_energy_flow():
    lc = easc.LoopController(400.0, 0.0, 0.0, 1e-3, 1.0, tank_initial=0.0)
    assert lc.tick(0.01, 0.5, 0.0) == pytest.approx(4.0)
    assert lc.dH_ex == 0.0 and lc.E_tank == 0.5
    f = lc.tick(0.01, 0.0, 0.002)
    assert f == pytest.approx(400 * 0.008)
    assert lc.dH_ex == pytest.approx(4.0 * 0.002)
    assert lc.E_tank == pytest.approx(0.5 - 0.008)
    assert lc.E_kin == pytest.approx(0.5 * 1.0 * (0.002 / 1e-3) ** 2)
    assert lc.E_pot == pytest.approx(0.5 * 400 * 0.008**2)
    assert lc.held_force == pytest.approx(f)
    assert lc.tank.level == lc.E_tank
    assert lc.credit(1.0) == pytest.approx(1.492)


def test_run_tank_helper():
    b = [0.1] * 10
    e = [0.05] * 10
    np.testing.assert_allclose(run_tank(b, e, 1.0), 1.0 + 0.05 * np.arange(1, 11), atol=1e-15)


def test_trajectory_closed_form():
    tr = easc.Trajectory(0.0, [(1.0, 1.0), (0.5, 2.0)])
    assert tr.duration == 3.0 and tr.goal == 0.5 and tr.dof == 1
    assert tr.evaluate(-1.0) == (0.0, 0.0)
    assert tr.evaluate(0.5) == (pytest.approx(0.5), pytest.approx(1.0))
    assert tr.evaluate(2.0) == (pytest.approx(0.75), pytest.approx(-0.25))
    assert tr.evaluate(10.0) == (0.5, 0.0)
    mj = easc.Trajectory([0.0, 1.0], [([1.0, 3.0], 2.0)], profile="minimum_jerk")
    u = 0.3
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p, v = mj.evaluate(0.6)
    assert p == [pytest.approx(s), pytest.approx(1.0 + 2.0 * s)]
    with pytest.raises(ValueError, match="duration"):
        easc.Trajectory(0.0, [(1.0, 0.0)])
    with pytest.raises(ValueError, match="profile"):
        easc.Trajectory(0.0, [(1.0, 1.0)], profile="cubic")


def test_estimator_preview_equals_lockstep_and_simulate():
    est = easc.EnergyEstimator(400.0, 1000.0, 40.0, 1e-3, 1.0, 1.0)
    tr = easc.Trajectory(0.0, [(1.0, 1.0)])
    prof = est.preview(tr)
    assert est.x_model is None  # preview runs on a copy
    steps = np.array([est.step(tr.evaluate(k * 1e-3)[0]) for k in range(len(prof["quanta"]))])
    np.testing.assert_array_equal(steps, prof["quanta"])
    np.testing.assert_allclose(prof["cumulative"], np.cumsum(prof["quanta"]), rtol=1e-12)
    _, s = easc.simulate(easc.ScenarioConfig.paper("ideal"))
    assert prof["total"] == pytest.approx(s["preview_budget_J"], abs=1e-12)
    with pytest.raises(ValueError, match="degrees of freedom"):
        est.preview(easc.Trajectory([0.0, 0.0], [([1.0, 1.0], 1.0)]))
