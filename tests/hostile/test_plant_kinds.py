"""Every plant kind and both causalities, end to end (issue 10): `easc run` and Python run the
velocity-source and the mass-spring-damper models, and their energy ledgers balance against
physics computed here, independently of the core; bad plant parameters, types and a causality
mismatch are clear errors (exit 1/2) naming the parameter and where it is written."""

from __future__ import annotations

import csv
import math
import re

import pytest

from conftest import EXAMPLES, assert_clean, run

SPRING = (EXAMPLES / "mass-spring-damper.yaml").read_text()
VS = (EXAMPLES / "velocity-source.yaml").read_text()
T = 1e-3  # rates.loop of both models
M, B, K = 1.0, 1.0, 30.0  # plant mass, damping, stiffness of both models


def _model(tmp_path, text, name="m.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(out):
    with open(out / "timeseries.csv", newline="") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _run(tmp_path, text):
    out = tmp_path / "out"
    proc = run(["run", _model(tmp_path, text), "--out", out])
    assert_clean(proc, allowed=(0,))
    return _rows(out)


def _columns(rows):
    return {k: [r[k] for r in rows] for k in rows[0]}


def velocity_source_balance(c, m=M, b=B, t=T):
    """Σ ΔH_ex and the physics of an ideal velocity drive over the same intervals: the row-k
    velocity is held over (t_{k-1}, t_k]; the drive pays ΔE_kin, the friction b v² T and the
    loss of each velocity jump ½ m Δv² (see plant/velocity_source.rs)."""
    v = c["v"]
    ex = sum(c["dH_ex"][1:])
    dkin = 0.5 * m * (v[-1] ** 2 - v[0] ** 2)
    friction = sum(b * vk * vk * t for vk in v[1:])
    jumps = sum(0.5 * m * (v[k] - v[k - 1]) ** 2 for k in range(1, len(v)))
    return ex, dkin + friction + jumps, friction


def _rk4_dissipation(x, v, f, m=M, b=B, k=K, t=T, n=20):
    """∫ b v² dt over one interval from (x, v) with f held: RK4 on the augmented state."""
    h = t / n

    def rhs(s):
        xx, vv, _ = s
        return (vv, (f - b * vv - k * xx) / m, b * vv * vv)

    s = (x, v, 0.0)
    for _ in range(n):
        k1 = rhs(s)
        k2 = rhs(tuple(a + 0.5 * h * d for a, d in zip(s, k1)))
        k3 = rhs(tuple(a + 0.5 * h * d for a, d in zip(s, k2)))
        k4 = rhs(tuple(a + h * d for a, d in zip(s, k3)))
        s = tuple(a + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4) for a, d1, d2, d3, d4 in zip(s, k1, k2, k3, k4))
    return s[2]


def spring_balance(c, m=M, b=B, k=K, t=T):
    """Σ ΔH_ex against ΔE_kin + ΔE_spring + the damper's dissipation, the latter integrated here
    by RK4 over each held interval (rest position 0)."""
    x, v, f = c["x"], c["v"], c["F"]
    ex = sum(c["dH_ex"][1:])
    dkin = 0.5 * m * (v[-1] ** 2 - v[0] ** 2)
    dspring = 0.5 * k * (x[-1] ** 2 - x[0] ** 2)
    diss = sum(_rk4_dissipation(x[j], v[j], f[j], m, b, k, t) for j in range(len(x) - 1))
    return ex, dkin + dspring + diss, diss


def test_velocity_source_run_balances_the_drives_work(tmp_path):
    c = _columns(_run(tmp_path, VS))
    assert len(c["t"]) == 3001
    ex, physics, friction = velocity_source_balance(c)
    assert ex > 1.0 and friction > 0.3  # the cart moved 1 m against 1 N*s/m
    assert abs(ex - physics) <= 1e-9 * ex, (ex, physics)
    # the commanded velocity is the robot's (an ideal source), and it reaches the goal
    assert all(abs(a - b) < 1e-12 for a, b in zip(c["F"][:-1], c["v"][1:]))
    assert abs(c["x"][-1] - 1.0) < 1e-3


def test_spring_run_balances_kinetic_spring_and_dissipated_energy(tmp_path):
    c = _columns(_run(tmp_path, SPRING))
    ex, physics, diss = spring_balance(c)
    assert diss > 0.1
    assert abs(ex - physics) <= 1e-9, (ex, physics)


def test_spring_free_response_is_the_damped_oscillation(tmp_path):
    # no control (zero gains): the plant released at 0.1 m swings freely
    text = SPRING.replace("params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }\n      observer",
                          "params: { kp: 0 N/m, ki: 0 N/(m*s), kd: 0 N*s/m }\n      observer")
    text = text.replace("      rest_position: 0 m\n", "      rest_position: 0 m\n      position: 0.1 m\n")
    c = _columns(_run(tmp_path, text))
    w0 = math.sqrt(K / M)
    z = B / (2 * math.sqrt(K * M))
    wd = w0 * math.sqrt(1 - z * z)
    for t, x, f in zip(c["t"], c["x"], c["F"]):
        assert f == 0.0
        ref = math.exp(-z * w0 * t) * (0.1 * math.cos(wd * t) + 0.1 * z * w0 / wd * math.sin(wd * t))
        assert abs(x - ref) < 1e-12, (t, x, ref)


# --- refused, clearly -------------------------------------------------------------------------


def test_a_spring_too_stiff_for_the_period_is_named_where_written(tmp_path):
    text = SPRING.replace("rates: { loop: 1 ms, sequence: 1 ms }", "rates: { loop: 1 s, sequence: 1 s }")
    text = text.replace("      stiffness: 30 N/m\n", "      stiffness: 1e9 N/m\n", 1)
    line = text[: text.index("      stiffness: 1e9 N/m")].count("\n") + 1
    for cmd in (["check"], ["run"]):
        proc = run([*cmd, _model(tmp_path, text), *(["--out", tmp_path / "o"] if cmd == ["run"] else [])])
        assert_clean(proc, allowed=(1,))
        assert "plant.stiffness[0]" in proc.stderr and f"m.yaml:{line}:" in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("which", ["pid", "lc_model"])
def test_a_velocity_law_without_virtual_damper_is_named(tmp_path, which):
    anchor = "kd: 20 N*s/m }\n      observer" if which == "pid" else "kd: 20 N*s/m }\n          robot_model"
    text = VS.replace(anchor, anchor.replace("kd: 20", "kd: 0"), 1)
    proc = run(["run", _model(tmp_path, text), "--out", tmp_path / "o"])
    assert_clean(proc, allowed=(1,))
    assert re.search(rf"m\.yaml:\d+:\d+: error\[E105\].*`{which}\.params\.kd\[0\]`", proc.stderr), proc.stderr


@pytest.mark.parametrize(
    "edit",
    [
        ("params: { type: velocity_source, mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
         "params: { type: mass_damper, mass: 1 kg, damping: 1 N*s/m }\n\nconnections"),
        ("params: { type: velocity_source, mass: 1 kg, damping: 1 N*s/m }\n          budget",
         "params: { type: mass_spring_damper, mass: 1 kg, damping: 1 N*s/m, stiffness: 1 N/m }\n          budget"),
    ],
    ids=["plant", "robot_model"],
)
def test_a_type_of_the_other_causality_is_refused_where_written(tmp_path, edit):
    assert VS.count(edit[0]) == 1
    text = VS.replace(*edit)
    proc = run(["run", _model(tmp_path, text), "--out", tmp_path / "o"])
    assert_clean(proc, allowed=(1,))
    assert "error[E005]" in proc.stderr and "steered by force" in proc.stderr, proc.stderr


# --- Python -----------------------------------------------------------------------------------


def _easc():
    return pytest.importorskip("easc")


def test_python_simulate_and_system_balance_both_new_stacks():
    easc = _easc()
    for path, balance, tol in ((EXAMPLES / "velocity-source.yaml", velocity_source_balance, 1e-9),
                               (EXAMPLES / "mass-spring-damper.yaml", spring_balance, 1e-9)):
        cfg = easc.load_model(str(path)).scenario
        cols, summary = easc.simulate(cfg)
        c = {k: list(map(float, v)) for k, v in cols.items()}
        ex, physics, _ = balance(c)
        assert abs(ex - physics) <= tol * max(1.0, abs(ex)), (path.name, ex, physics)
        assert abs(summary["energy_exchanged_J"] - sum(c["dH_ex"])) < 1e-12
        # the stepping System is the same run, tick for tick
        sys = easc.System(cfg)
        for k in range(50):
            rec = sys.step()
            assert rec.dH_ex == c["dH_ex"][k] and rec.x == c["x"][k]


def test_python_keywords_for_the_new_parameters_come_from_the_table():
    easc = _easc()
    cfg = easc.ScenarioConfig(plant_type="mass_spring_damper", plant_stiffness=30.0,
                              robot_model_type="mass_spring_damper", robot_model_stiffness=30.0)
    cols, _ = easc.simulate(cfg)
    c = {k: list(map(float, v)) for k, v in cols.items()}
    assert abs(cols["x"][-1] - 1.0) < 0.05
    # plant damping 1 (the paper's ideal scenario), stiffness 30
    ex, physics, _ = spring_balance(c, m=1.0, b=1.0, k=30.0)
    assert abs(ex - physics) <= 1e-9
    # a causality mismatch names the robot model's type
    with pytest.raises(ValueError, match=r"easc\.energy_estimator\.robot_model\.type"):
        easc.ScenarioConfig(plant_type="velocity_source")
    with pytest.raises(ValueError, match="plant_type"):
        easc.ScenarioConfig(plant_type="pendulum")
    with pytest.raises((TypeError, ValueError), match="plant_stiffness"):
        easc.ScenarioConfig(plant_stiffness=3.0)  # a mass-damper has no spring
