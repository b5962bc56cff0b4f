"""Every component in every supported dimension (1 to 12): an N-DOF component is N decoupled
1-DOF ones; a dimension outside the list raises ValueError naming `dof` and the range."""

import pytest

import easc

SUPPORTED = list(range(1, 13))
RANGE = "one of [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]"


def axes(n):
    """Per-axis parameters: every axis different."""
    return [1.0 + 0.25 * j for j in range(n)], [0.1 * j for j in range(n)]


def as_list(v, n):
    return [v] if n == 1 else list(v)


@pytest.mark.parametrize("n", SUPPORTED)
def test_mass_damper_axes_are_one_dof_mass_dampers(n):
    mass, damping = axes(n)
    md = easc.MassDamper(mass if n > 1 else mass[0], damping if n > 1 else damping[0], 1e-3, dof=n)
    ones = [easc.MassDamper(mass[j], damping[j], 1e-3) for j in range(n)]
    for k in range(50):
        f = [0.5 * (j + 1) * (-1) ** k for j in range(n)]
        x = as_list(md.step(f if n > 1 else f[0]), n)
        for j in range(n):
            assert x[j] == ones[j].step(f[j])
    ke = sum(o.kinetic_energy for o in ones)
    assert abs(md.kinetic_energy - ke) <= 1e-15 * (1 + ke)


@pytest.mark.parametrize("n", [7, 12])
def test_loop_controller_and_estimator_in_n_dof(n):
    mass, damping = axes(n)
    goal = [0.1 * (j + 1) for j in range(n)]
    lc = easc.LoopController(400.0, 1000.0, 40.0, 1e-3, mass, dof=n)
    ones = [easc.LoopController(400.0, 1000.0, 40.0, 1e-3, mass[j]) for j in range(n)]
    f = lc.tick(goal, 0.25, [0.0] * n)
    assert f == [o.tick(goal[j], 0.0, 0.0) for j, o in enumerate(ones)]
    # a move of 1 mm per axis under the held forces: dH_ex = Σ F_j · 1 mm
    lc.tick(goal, 0.0, [1e-3] * n)
    for j, o in enumerate(ones):
        o.tick(goal[j], 0.0, 1e-3)
    assert abs(lc.dH_ex - sum(f) * 1e-3) <= 1e-12
    assert abs(lc.E_tank - (0.25 - lc.dH_ex)) <= 1e-15
    assert lc.dH_ex > 0.1
    tr = easc.Trajectory([0.0] * n, [(goal, 1.0)])
    assert tr.dof == n and tr.goal == goal
    est = easc.EnergyEstimator(400.0, 1000.0, 40.0, 1e-3, mass, damping)
    p = est.preview(tr)
    assert p["x_model"].shape == (1001, n)
    # the budget of N decoupled axes is the sum of the axes' budgets
    total = sum(
        easc.EnergyEstimator(400.0, 1000.0, 40.0, 1e-3, mass[j], damping[j])
        .preview(easc.Trajectory(0.0, [(goal[j], 1.0)]))["total"]
        for j in range(n)
    )
    assert abs(p["total"] - total) <= 1e-12 * total


@pytest.mark.parametrize("causality", ["force_position", "velocity_momentum"])
def test_sampler_in_twelve_dof(causality):
    s = easc.EnergySampler([0.0] * 12, causality)
    assert s.sample([2.0] * 12, [0.5] * 12) == 12.0
    assert s.previous_feedback == [0.5] * 12


@pytest.mark.parametrize("make", [
    lambda n: easc.ScenarioConfig(dof=n),
    lambda n: easc.Pid([400.0] * n, 0.0, 0.0, 1e-3),
    lambda n: easc.LoopController(400.0, 0.0, 0.0, 1e-3, 1.0, dof=n),
    lambda n: easc.MassDamper([1.0] * n, 0.0, 1e-3),
    lambda n: easc.Trajectory([0.0] * n, [([1.0] * n, 1.0)]),
    lambda n: easc.EnergyEstimator(400.0, 0.0, 40.0, 1e-3, 1.0, 1.0, dof=n),
    lambda n: easc.EnergySampler([0.0] * n),
])
@pytest.mark.parametrize("n", [0, 13, 64])
def test_unsupported_dimension_raises_value_error_with_the_range(make, n):
    with pytest.raises(ValueError, match=r"`dof` = %d: expected .*%s" % (n, RANGE.replace("[", r"\[").replace("]", r"\]"))):
        make(n)


def test_twelve_dof_scenario_simulates():
    cols, summary = easc.simulate(easc.ScenarioConfig(dof=12, duration=0.5))
    assert cols["x"].shape == (501, 12)
    # 12 identical axes of the paper's cart: each axis is the 1-DOF run
    one, _ = easc.simulate(easc.ScenarioConfig(dof=1, duration=0.5))
    for j in range(12):
        assert (cols["x"][:, j] == one["x"]).all()
