"""Hypothesis property tests."""

import copy
from fractions import Fraction

import numpy as np
from hypothesis import given, settings, strategies as st

import easc
from easc.testing import closed_loop, plant_of, tank_balance_error

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
energy = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=1, max_value=3).flatmap(
    lambda n: st.lists(st.tuples(st.lists(finite, min_size=n, max_size=n),
                                 st.lists(finite, min_size=n, max_size=n)),
                       min_size=1, max_size=30)),
       st.sampled_from(["force_position", "velocity_momentum"]))
def test_sampling_never_alters_signals(ticks, causality):
    """The sampler returns St·ΔFb and leaves the signals it reads exactly as they were."""
    n = len(ticks[0][0])
    fb0 = [0.0] * n
    s = easc.EnergySampler(fb0 if n > 1 else 0.0, causality)
    prev = fb0
    for steer, fb in ticks:
        steer_in, fb_in = copy.copy(steer), copy.copy(fb)
        arg_s = steer_in if n > 1 else steer_in[0]
        arg_f = fb_in if n > 1 else fb_in[0]
        dh = s.sample(arg_s, arg_f)
        assert steer_in == steer and fb_in == fb   # inputs untouched
        ref = sum(a * (b - c) for a, b, c in zip(steer, fb, prev))
        assert abs(dh - ref) <= 1e-9 * (1 + sum(abs(a * (b - c)) for a, b, c in zip(steer, fb, prev)))
        prev = fb
        assert s.previous_feedback == (fb if n > 1 else fb[0])


@settings(max_examples=25, deadline=None)
@given(st.floats(min_value=0.3, max_value=6.0), st.floats(min_value=50.0, max_value=800.0))
def test_observing_a_loop_does_not_change_it(b, kp):
    """An extra sampler watching (F, x) of a closed loop changes none of its signals, and its
    Σ dH equals the loop controller's Σ dH_ex."""
    cfg = easc.ScenarioConfig.paper("friction").replace(plant_damping=b, control_law_kp=kp,
                                                        duration=0.5)
    ref = closed_loop(cfg)

    class Watched:
        def __init__(self, inner):
            self.inner, self.s, self.dh = inner, easc.EnergySampler(0.0), []

        def step(self, f):
            x = self.inner.step(f)
            self.dh.append(self.s.sample(f, x))
            return x

        @property
        def velocity(self):  # the plant's velocity, reported to the controller as before
            return self.inner.velocity

    w = Watched(plant_of(cfg))
    got = closed_loop(cfg, w)
    for k in ref:
        assert np.array_equal(ref[k], got[k]), k
    # the watcher samples F(k) over (x(k), x(k+1)) right after the plant step; the loop
    # controller books the same interval at tick k+1
    np.testing.assert_allclose(w.dh[:-1], got["dH_ex"][1:], rtol=1e-12, atol=1e-18)
    assert got["dH_ex"][0] == 0.0


@settings(max_examples=200, deadline=None)
@given(energy, st.lists(st.tuples(energy, energy), min_size=0, max_size=200))
def test_tank_level_is_initial_plus_budget_minus_exchanged(initial, flows):
    t = easc.EnergyTank(initial)
    acc = Fraction(initial)
    bound = 0.0
    for b, e in flows:
        level = t.update(b, e)
        acc += Fraction(b) - Fraction(e)
        # each quantum q is converted to integer attojoules once (q*1e18 in floating point,
        # then rounded): |error| <= |q|*2^-52 + 1 aJ; the ledger sum itself is exact; the
        # level is one float conversion away
        bound += (abs(b) + abs(e)) * 2.3e-16 + 2e-18
        assert abs(Fraction(level) - acc) <= Fraction(bound + abs(float(acc)) * 2.3e-16 + 1e-18)
    credited = sum((Fraction(b) for b, _ in flows), Fraction(0))
    assert abs(Fraction(t.credited) - credited) <= Fraction(bound + abs(float(credited)) * 2.3e-16 + 1e-18)


@settings(max_examples=15, deadline=None)
@given(st.floats(min_value=0.2, max_value=5.0), st.floats(min_value=0.0, max_value=1.0),
       st.sampled_from(["ideal", "friction", "adapted"]))
def test_tank_balance_holds_in_any_scenario(b, e0, which):
    cfg = easc.ScenarioConfig.paper(which).replace(plant_damping=b, energy_tank_initial=e0, duration=2.0)
    cols, s = easc.simulate(cfg)
    assert tank_balance_error(cols, e0) < 1e-12
    assert abs(s["e_tank_final_J"] - (e0 + s["budget_sent_J"] - s["energy_exchanged_J"])) < 1e-9
