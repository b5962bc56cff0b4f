"""The Python stack (`easc.Controller`): the core's sequence layer and loop layer around a plant
written in Python, the two messages between them (`Down`, `Up`), multi-rate, the safe
behaviour, and the summary -- each checked against `simulate`, the command line, or a closed
form."""

import math
import os
from fractions import Fraction

import numpy as np
import pytest

import easc
from easc.plot import read_run
from easc.testing import closed_loop, tank_balance_error

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(ROOT, "examples")


class PyMassDamper:
    """m v' = F - b v with F held over each period, integrated exactly in Python (zero-order
    hold, a = b/m): v+ = e^(-aT) v + phi1 F/m, x+ = x + phi1 v + phi2 F/m with
    phi1 = (1 - e^(-aT))/a and phi2 = (T - phi1)/a (T and T^2/2 for b = 0)."""

    def __init__(self, m, b, period, x=0.0, v=0.0):
        self.m, self.x, self.velocity = m, x, v
        a = b / m
        if a == 0.0:
            self.decay, self.phi1, self.phi2 = 1.0, period, period * period / 2.0
        else:
            self.decay = math.exp(-a * period)
            self.phi1 = -math.expm1(-a * period) / a
            self.phi2 = (period - self.phi1) / a

    def step(self, f):
        acc, v = f / self.m, self.velocity
        self.x += self.phi1 * v + self.phi2 * acc
        self.velocity = self.decay * v + self.phi1 * acc
        return self.x


def python_plant(cfg):
    d = cfg.to_dict()
    return PyMassDamper(d["plant_mass"], d["plant_damping"], d["rates_loop"],
                        d["plant_position"], d["plant_velocity"])


ENERGY_KEYS = ("budget_sent_J", "energy_exchanged_J", "energy_exchanged_in_window_J",
               "preview_budget_J", "e_tank_min_window_J", "e_tank_max_window_J",
               "e_tank_end_window_J", "e_tank_min_after_J", "e_tank_max_after_J",
               "e_tank_final_J", "energy_returned_after_window_J", "final_kinetic_energy_J")


@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_python_mass_damper_matches_simulate(which):
    """The stack closed around a mass-damper written in Python gives simulate's run: the
    tank to 1e-12 J, the motion to 1e-12 m, and the core's summary of the same figures."""
    cfg = easc.ScenarioConfig.paper(which)
    py, s = closed_loop(cfg, python_plant(cfg), summary=True)
    rust, rs = easc.simulate(cfg)
    assert len(py["t"]) == len(rust["t"]) == cfg.ticks
    np.testing.assert_allclose(py["E_tank"], rust["E_tank"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(py["x"], rust["x"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(py["v"], rust["v"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(py["dH_ex"], rust["dH_ex"], rtol=0, atol=1e-12)
    assert np.array_equal(py["in_window"], rust["in_window"])
    assert s["ticks"] == rs["ticks"] == cfg.ticks
    for k in ENERGY_KEYS:
        assert s[k] == pytest.approx(rs[k], abs=1e-12), k
    assert s["window_end_s"] == rs["window_end_s"]
    assert (s["goal_reached_s"] is None) == (rs["goal_reached_s"] is None)
    if rs["goal_reached_s"] is not None:
        assert s["goal_reached_s"] == pytest.approx(rs["goal_reached_s"], abs=1.5 * cfg.period)
    # the tank is the ledger of its own messages, exactly
    assert tank_balance_error(py) < 1e-12


@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_rust_mass_damper_in_python_loop_gives_simulate_bit_for_bit(which):
    """With the config's own mass-damper stepped from Python, every column and every summary
    figure is simulate's exactly: one tick, one summary, both from the core."""
    cfg = easc.ScenarioConfig.paper(which)
    py, s = closed_loop(cfg, summary=True)
    rust, rs = easc.simulate(cfg)
    for k in easc.COLUMNS:
        assert np.array_equal(py[k], rust[k]), k
    assert s == rs


def test_messages_carry_the_tick():
    """Down and Up of every tick against what the tick recorded and against each other."""
    cfg = easc.ScenarioConfig.paper("adapted")
    ctl = easc.Controller(cfg)
    plant = python_plant(cfg)
    x, sent, booked = 0.0, 0, 0
    e_tank = Fraction(0)
    for k in range(600):
        f = ctl.step(x, plant.velocity)
        d, u = ctl.down, ctl.up
        assert d.tick == u.tick == k == ctl.ticks - 1
        assert isinstance(d.budget_aj, int)
        assert d.dh_budget == u.dh_budget == ctl.dH_budget
        # the exact count is the joule value rounded once to the attojoule
        assert abs(Fraction(d.dh_budget) * 10**18 - d.budget_aj) <= 1
        assert (d.setpoint, d.x_model, d.rate, d.in_window) == (ctl.sp, ctl.x_model, ctl.rate,
                                                                 ctl.in_window)
        assert u.steering == f and u.feedback == x == u.position == ctl.x
        assert u.setpoint == d.setpoint and u.fresh and not u.safe
        assert (u.dh_ex, u.e_kin, u.e_pot, u.e_tank) == (ctl.dH_ex, ctl.E_kin, ctl.E_pot,
                                                         ctl.E_tank)
        # E_tank(k) = E_tank(k-1) + dH_budget(k) - dH_ex(k) (eq. 5)
        e_tank += Fraction(d.dh_budget) - Fraction(u.dh_ex)
        assert abs(float(Fraction(u.e_tank) - e_tank)) < 1e-12
        sent += d.budget_aj
        booked += d.budget_aj
        assert d.to_dict()["budget_aj"] == d.budget_aj
        assert u.to_dict() == {n: getattr(u, n) for n in u.to_dict()}
        x = plant.step(f)
    assert sent > 0
    c = ctl.counters
    assert c["credited_aj"] == booked and c["discarded_aj"] == 0
    assert c["ticks"] == 600 and c["starved"] == 0 and c["safe_ticks"] == 0
    assert c["tripped"] is None
    assert c["exchanged"] == pytest.approx(ctl.summary()["energy_exchanged_J"], abs=1e-12)


def test_multi_dof_messages_are_lists():
    base = easc.ScenarioConfig.paper("friction").to_dict()
    cfg = easc.ScenarioConfig(dof=2, **{k: v for k, v in base.items()
                                        if k not in ("dof", "waypoints")}).replace(
        waypoints=[([1.0, -0.5], 1.0)])
    ctl = easc.Controller(cfg)
    f = ctl.step([0.0, 0.0])
    f = ctl.step([0.0, 0.0])
    assert isinstance(f, list) and len(f) == 2
    assert ctl.up.steering == f
    sp = ctl.down.setpoint
    assert len(sp) == 2 and sp[0] == pytest.approx(1e-3) and sp[1] == pytest.approx(-0.5e-3)
    # Kp e + Ki T e + Kd e / T on each DOF (PID 400/1000/40, T = 1 ms, e = sp)
    for i in range(2):
        assert f[i] == pytest.approx(sp[i] * (400 + 1000 * 1e-3 + 40 / 1e-3), rel=1e-12)


def _model_at(seq_ms):
    with open(os.path.join(EXAMPLES, "paper-adapted.yaml")) as fh:
        text = fh.read()
    assert "sequence: 1 ms" in text
    return easc.load_model_str(text.replace("sequence: 1 ms", f"sequence: {seq_ms} ms"),
                               "adapted-multi-rate.yaml")


def test_multi_rate_is_system_multi_rate_and_the_command_line(tmp_path):
    """A model whose sequence layer runs every 10 loop ticks: the Python stack at
    `Model.divider` gives System(cfg, divider), simulate(cfg, divider) and `easc run` of the
    model exactly -- and not the single-rate run."""
    m = _model_at(10)
    assert m.divider == 10 and m.sequence_period == pytest.approx(10 * m.loop_period)
    cfg = m.scenario
    py, s = closed_loop(cfg, divider=m.divider, summary=True)
    rust, rs = easc.simulate(cfg, m.divider)
    for k in easc.COLUMNS:
        assert np.array_equal(py[k], rust[k]), k
    assert s == rs
    sys_cols = easc.System(cfg, m.divider).run()
    assert np.array_equal(sys_cols["E_tank"], py["E_tank"])
    single, _ = easc.simulate(cfg, 1)
    assert not np.array_equal(single["rate"], py["rate"])

    path = tmp_path / "adapted-multi-rate.yaml"
    with open(os.path.join(EXAMPLES, "paper-adapted.yaml")) as fh:
        path.write_text(fh.read().replace("sequence: 1 ms", "sequence: 10 ms"))
    code, runs = easc._easc.cli_main(["easc", "run", str(path), "--out", str(tmp_path / "out")])
    assert code == 0 and len(runs) == 1
    cols, figures = read_run(runs[0])
    for k in ("t", "sp", "x", "x_model", "F", "dH_budget", "dH_ex", "E_tank", "rate"):
        assert np.array_equal(np.asarray(cols[k], dtype=float).ravel(), py[k]), k
    assert figures["e_tank_min_window_J"] == s["e_tank_min_window_J"]


def _first_reaction(divider, ticks=200):
    """First tick whose down message changes when the measurement of tick 12 is off by -1 cm
    (the tank servo of the adapted scenario reacts to the energy that costs)."""
    cfg = _model_at(10).scenario
    a, b = easc.Controller(cfg, divider), easc.Controller(cfg, divider)
    for k in range(ticks):
        a.step(0.0)
        b.step(-1e-2 if k == 12 else 0.0)
        if a.down.to_dict() != b.down.to_dict():
            return k
    return None


def test_multi_rate_bursts_setpoints_at_sequence_ticks():
    """divider 10: the down messages of ticks 10j..10j+9 are computed together at tick 10j from
    the feedback then, so the sequence layer reacts to a measurement only at a sequence tick;
    at divider 1 it reacts at the very next tick."""
    assert _first_reaction(1) == 13
    k = _first_reaction(10)
    assert k is not None and k > 13 and k % 10 == 0
    assert easc.Controller(_model_at(10).scenario, 10).divider == 10


@pytest.mark.parametrize("bad", [0, -1, 100001, 2**40])
def test_divider_out_of_range_is_refused(bad):
    cfg = easc.ScenarioConfig.paper("ideal")
    for make in (lambda: easc.Controller(cfg, bad), lambda: easc.System(cfg, bad),
                 lambda: easc.simulate(cfg, bad)):
        with pytest.raises(ValueError, match=r"`divider` = .*1 to 100000"):
            make()


def test_trip_brakes_the_python_plant_to_rest_and_discards_budget():
    """After `trip("stall")` the loop layer brakes: F(k) = -Kd (x(k) - x(k-1)) / T, the tank
    books no budget (it is counted as discarded), and the robot comes to rest."""
    cfg = easc.ScenarioConfig.paper("ideal")
    ctl = easc.Controller(cfg)
    plant = python_plant(cfg)
    x = 0.0
    for _ in range(400):
        x = plant.step(ctl.step(x, plant.velocity))
    assert plant.velocity > 0.5  # mid-ramp
    ctl.trip("stall")
    k_trip = ctl.ticks
    prev = ctl.x
    discarded = 0
    e_before = ctl.E_tank
    exchanged = Fraction(0)
    for k in range(2000):
        v_last = plant.velocity
        f = ctl.step(x, v_last)
        u, d = ctl.up, ctl.down
        assert u.safe and ctl.safe and u.dh_budget == 0.0 and ctl.dH_budget == 0.0
        assert f == -40.0 * (x - prev) / cfg.period
        discarded += d.budget_aj
        exchanged += Fraction(u.dh_ex)
        prev = x
        x = plant.step(f)
    assert abs(plant.velocity) < 1e-9
    c = ctl.counters
    assert c["tripped"] == {"tick": k_trip, "cause": "stall"}
    assert c["safe_ticks"] == 2000 and c["discarded_aj"] == discarded > 0
    # only the exchange moves the tank once tripped; braking returns energy to it
    assert abs(float(Fraction(ctl.E_tank) - (Fraction(e_before) - exchanged))) < 1e-12
    assert ctl.E_tank > e_before
    s = ctl.summary()
    assert s["ticks"] == 2400
    # the plant mass of the config (1 kg) and the velocity measured at the last tick
    assert s["final_kinetic_energy_J"] == pytest.approx(0.5 * v_last ** 2, rel=1e-15)


def test_trip_cause_must_be_known():
    ctl = easc.Controller(easc.ScenarioConfig.paper("ideal"))
    with pytest.raises(ValueError, match="`cause`.*stall"):
        ctl.trip("tired")
    assert not ctl.safe and ctl.counters["tripped"] is None


def test_bad_velocity_is_refused_without_state_change():
    cfg = easc.ScenarioConfig.paper("ideal")
    a, b = easc.Controller(cfg), easc.Controller(cfg)
    for _ in range(5):
        a.step(0.0, 0.0), b.step(0.0, 0.0)
    before = (a.ticks, a.E_tank, a.sp, a.down.to_dict(), a.up.to_dict(), a.summary())
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"velocity `v`.*Controller\.step"):
            a.step(0.0, bad)
    with pytest.raises(TypeError, match="`v` must be a float"):
        a.step(0.0, "fast")
    assert (a.ticks, a.E_tank, a.sp, a.down.to_dict(), a.up.to_dict(), a.summary()) == before
    for x in np.linspace(0, 0.01, 20):
        assert a.step(float(x), 1.0) == b.step(float(x), 1.0)
    assert a.summary() == b.summary()


def test_velocity_defaults_to_backward_difference():
    cfg = easc.ScenarioConfig.paper("ideal")
    ctl = easc.Controller(cfg)
    ctl.step(0.0)
    assert ctl.v == 0.0  # the configured initial velocity
    ctl.step(2e-6)
    assert ctl.v == 2e-6 / cfg.period
    s = ctl.summary()
    assert s["final_kinetic_energy_J"] == pytest.approx(0.5 * 1.0 * (2e-6 / cfg.period) ** 2,
                                                       rel=1e-15)


def test_docs_stack_example_runs():
    """The example of docs/python.md's stack section, run as written (its asserts included)."""
    with open(os.path.join(ROOT, "docs", "python.md")) as fh:
        text = fh.read()
    section = text[text.index("## Stepping from Python"):text.index("## Sweeps")]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert "easc.Controller(cfg)" in code and "ctl.summary(" in code
    scope: dict = {}
    exec(compile(code, "docs/python.md", "exec"), scope)
    assert scope["down"].tick == scope["up"].tick == scope["cfg"].ticks - 1


def test_hold_position_holds_where_the_robot_was_at_the_first_safe_tick():
    """safe_behaviour="hold_position": after the trip the setpoint is the position measured at
    the first safe tick, the PID settles the Python robot there, and no budget is booked."""
    cfg = easc.ScenarioConfig.paper("ideal")
    ctl = easc.Controller(cfg, safe_behaviour="hold_position")
    plant = python_plant(cfg)
    x = 0.0
    for _ in range(400):
        x = plant.step(ctl.step(x, plant.velocity))
    ctl.trip()
    held = x
    for _ in range(5000):
        x = plant.step(ctl.step(x, plant.velocity))
        assert ctl.up.setpoint == held and ctl.up.safe and ctl.up.dh_budget == 0.0
    assert abs(x - held) < 1e-6 and abs(plant.velocity) < 1e-6
    assert ctl.counters["tripped"] == {"tick": 400, "cause": "stall"}


def test_unknown_safe_behaviour_is_refused():
    with pytest.raises(ValueError, match=r'`safe_behaviour` = "coast": expected one of "brake", '
                                         r'"hold_position"'):
        easc.Controller(easc.ScenarioConfig.paper("ideal"), safe_behaviour="coast")
