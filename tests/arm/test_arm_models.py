"""The Panda scenarios of issue 11 as model files (examples/arm-*.yaml, the one description of
each): `easc run` of an easc built with the cargo feature `mujoco` (EASC_ARM_BIN) on every file,
each claim read back from its outputs, with MuJoCo's own contact record (the example binary of
easc-mujoco on the same file: its end_effector.csv) as the independent reference for the
obstacle; and `easc check` reporting a wrong joint count, a bad obstacle, a bad reaction or a bad
Cartesian waypoint at its file line. Needs `eval "$(bash scripts/setup-mujoco.sh)"`.
"""

import csv
import json
import os
import re

import pytest

from armrun import EXAMPLES, easc, example

SCENARIOS = ("ideal", "payload", "adapted", "obstacle", "cartesian")

if not os.environ.get("MUJOCO_DYNAMIC_LINK_DIR"):
    pytest.skip("MuJoCo not set up (eval \"$(bash scripts/setup-mujoco.sh)\")", allow_module_level=True)


# the stated bounds (docs/arm.md)
IDEAL_TANK_BOUND_J = 1e-9       # |E_tank| in the budget window, ideal
ADAPTED_FLOOR_SHARE = 0.01      # adapted: min E_tank >= -1 % of the budget sent
DETECTION_DELAY_S = 0.05        # obstacle: contact event within 50 ms of MuJoCo's first contact
CONTACT_ENERGY_LIMIT_J = 0.5    # obstacle: energy the arm puts into the box


def rows(d, name):
    with open(d / name) as f:
        return list(csv.DictReader(f))


def summary(d):
    return json.loads((d / "summary.json").read_text())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("arm-models")
    out = {}
    for name in SCENARIOS:
        d = base / name
        p = easc("run", EXAMPLES / f"arm-{name}.yaml", "-o", d)
        assert p.returncode == 0, p.stderr
        out[name] = d
    return out


@pytest.fixture(scope="module")
def mujoco_obstacle(tmp_path_factory):
    """MuJoCo's contacts and the energy into them, from the same model file."""
    d = tmp_path_factory.mktemp("arm-obstacle-reference") / "obstacle"
    p = example(EXAMPLES / "arm-obstacle.yaml", d)
    assert p.returncode == 0, p.stderr
    return d


def test_ideal_keeps_the_tank_at_zero(runs):
    s = summary(runs["ideal"])
    f = s["figures"]
    assert abs(f["e_tank_min_window_J"]) < IDEAL_TANK_BOUND_J
    assert abs(f["e_tank_max_window_J"]) < IDEAL_TANK_BOUND_J
    assert f["budget_sent_J"] > 1.0
    assert f["goal_reached_s"] is not None and f["final_position_error_m"] < 1e-3
    assert s["events"] == []


def test_payload_takes_the_tank_negative_and_the_arm_lags(runs):
    fi, fp = summary(runs["ideal"])["figures"], summary(runs["payload"])["figures"]
    # the planner's model is the same: the same budget; the heavier arm takes more
    assert fp["budget_sent_J"] == pytest.approx(fi["budget_sent_J"], rel=1e-12)
    assert fp["e_tank_min_window_J"] < -0.3
    # the arm lags the model (the ideal one follows it exactly) and the goal later or never
    assert fp["max_model_deviation_m"] > 0.01 > fi["max_model_deviation_m"]
    assert fp["goal_reached_s"] is None or fp["goal_reached_s"] > fi["goal_reached_s"]
    assert fp["e_tank_final_J"] == pytest.approx(fp["budget_sent_J"] - fp["energy_exchanged_J"], abs=1e-9)


def test_adapted_keeps_the_tank_up_and_reaches_the_goal(runs):
    s = summary(runs["adapted"])
    f = s["figures"]
    ts = rows(runs["adapted"], "timeseries.csv")
    e_min = min(float(r["E_tank"]) for r in ts)
    assert e_min >= -ADAPTED_FLOOR_SHARE * f["budget_sent_J"], (e_min, f["budget_sent_J"])
    # time scaling did it: the plan ran slower than nominal, and the unscaled run goes negative
    assert min(float(r["rate"]) for r in ts) < 0.2
    assert summary(runs["payload"])["figures"]["e_tank_min_window_J"] < -0.3
    # the goal within the file's tolerance (5 cm; the payload's static sag is 0.029 rad)
    assert f["goal_reached_s"] is not None and f["final_position_error_m"] < 0.05


def test_obstacle_contact_is_detected_reported_and_bounded(runs, mujoco_obstacle):
    s = summary(runs["obstacle"])
    contact = [e for e in s["events"] if e["kind"] == "contact"]
    assert contact, s["events"]
    t_event = contact[0]["t_s"]
    # MuJoCo's first contact (its own contact list) is the independent reference
    ee = rows(mujoco_obstacle, "end_effector.csv")
    first = next(float(r["t"]) for r in ee if int(r["contacts"]) > 0)
    assert first <= t_event <= first + DETECTION_DELAY_S, (first, t_event)
    # the same file on the example's host: the same events
    assert summary(mujoco_obstacle)["events"] == s["events"]
    e_max = max(float(r["contact_energy"]) for r in ee)
    assert 0 < e_max < CONTACT_ENERGY_LIMIT_J
    assert int(ee[-1]["contacts"]) == 0  # off the box at the end
    # the arm backed off: from the tick after the alarm, no budget; the setpoint goes back to
    # the plan's setpoint 0.3 s (back_off_time) before the alarm and stays there
    ts = rows(runs["obstacle"], "timeseries.csv")
    period = 1e-3
    k_alarm = round(t_event / period)
    after = ts[k_alarm + 1:]
    assert after and all(float(r["dH_budget"]) == 0.0 for r in after)
    back = ts[round((t_event - 0.3) / period)]
    last = ts[-1]
    for j in range(7):
        assert float(last[f"sp_{j}"]) == pytest.approx(float(back[f"sp_{j}"]), abs=2e-3)
    assert s["figures"]["goal_reached_s"] is None


def test_obstacle_without_a_reaction_keeps_pushing(tmp_path):
    text = (EXAMPLES / "arm-obstacle.yaml").read_text()
    assert "reaction: back_off" in text
    p = tmp_path / "push.yaml"
    p.write_text(text.replace("reaction: back_off", "reaction: none").replace(
        "          back_off_time: 0.3 s\n", ""))
    d = tmp_path / "push"
    r = example(p, d)
    assert r.returncode == 0, r.stderr
    ee = rows(d, "end_effector.csv")
    assert max(float(r["contact_energy"]) for r in ee) > 20 * CONTACT_ENERGY_LIMIT_J
    assert int(ee[-1]["contacts"]) > 0


def test_stop_holds_where_the_alarm_was_raised(tmp_path):
    p = tmp_path / "stop.yaml"
    p.write_text((EXAMPLES / "arm-obstacle.yaml").read_text().replace(
        "reaction: back_off", "reaction: stop").replace("          back_off_time: 0.3 s\n", ""))
    d = tmp_path / "stop"
    assert easc("run", p, "-o", d).returncode == 0
    s = summary(d)
    t_event = next(e["t_s"] for e in s["events"] if e["kind"] == "contact")
    ts = rows(d, "timeseries.csv")
    k = round(t_event / 1e-3)
    # the setpoint held at the position the robot reported with the alarm
    for j in range(7):
        assert float(ts[-1][f"sp_{j}"]) == pytest.approx(float(ts[k][f"x_{j}"]), abs=1e-9)
        assert float(ts[k + 5][f"sp_{j}"]) == pytest.approx(float(ts[-1][f"sp_{j}"]), abs=1e-12)


def test_cartesian_goes_through_the_pose(runs, tmp_path):
    f = summary(runs["cartesian"])["figures"]
    assert f["goal_reached_s"] is not None and f["final_position_error_m"] < 0.05
    # the example's end-effector record: the hand passes within 5 mm of the pose at 1.5 s
    d = tmp_path / "cartesian"
    r = example(EXAMPLES / "arm-cartesian.yaml", d)
    assert r.returncode == 0, r.stderr
    ee = rows(d, "end_effector.csv")
    near = min(((float(e["x"]) - 0.45) ** 2 + (float(e["y"]) - 0.15) ** 2 + (float(e["z"]) - 0.45) ** 2) ** 0.5
               for e in ee[1400:1800])
    assert near < 5e-3, near
    # both hosts of the file: the same tank
    assert summary(d)["figures"]["e_tank_final_J"] == pytest.approx(f["e_tank_final_J"], abs=1e-12)


def edit(tmp_path, src, old, new):
    text = (EXAMPLES / src).read_text()
    assert old in text, old
    p = tmp_path / src
    p.write_text(text.replace(old, new, 1))
    return p


def line_of(path, pattern):
    return next(i + 1 for i, l in enumerate(path.read_text().splitlines()) if re.search(pattern, l))


@pytest.mark.parametrize("src,old,new,at,what", [
    # a wrong joint count: the UR5 has 6 joints, the model 7
    ("arm-ideal.yaml", "      robot: panda\n      position", "      robot: ur5\n      position",
     r"robot: ur5", "6 joint DOF"),
    # a bad obstacle: two values, a negative edge, one edge 0, on a point-mass plant
    ("arm-obstacle.yaml", "obstacle_size: [0.1 m, 0.1 m, 0.1 m]", "obstacle_size: [0.1 m, 0.1 m]",
     r"obstacle_size", "three values"),
    ("arm-obstacle.yaml", "obstacle_size: [0.1 m, 0.1 m, 0.1 m]", "obstacle_size: [0.1 m, -0.1 m, 0.1 m]",
     r"obstacle_size", "out of range"),
    ("arm-obstacle.yaml", "obstacle_size: [0.1 m, 0.1 m, 0.1 m]", "obstacle_size: [0.1 m, 0 m, 0.1 m]",
     r"obstacle_size", "all 0"),
    ("arm-obstacle.yaml", "obstacle_center: [0.4 m, 0 m, 0.82 m]", "obstacle_center: [0.4 m, 0 m, 82 m]",
     r"obstacle_center", "out of range"),
    # a bad reaction
    ("arm-obstacle.yaml", "reaction: back_off", "reaction: retreat", r"reaction: retreat", "back_off"),
    ("arm-obstacle.yaml", "back_off_time: 0.3 s", "back_off_time: 0 s", r"back_off_time", "out of range"),
    ("arm-obstacle.yaml", "reaction: back_off", "reaction: stop", r"back_off_time", "no meaning with `reaction: stop`"),
    # a bad Cartesian waypoint
    ("arm-cartesian.yaml", "pose: [0.45 m, 0.15 m, 0.45 m]", "pose: [0.45 m, 0.15 m]", r"pose:", "three values"),
    ("arm-cartesian.yaml", "pose: [0.45 m, 0.15 m, 0.45 m]", "pose: [0.45 m, 0.15 m, 0.45 m], goal: 0 m",
     r"pose:", "both `goal` and `pose`"),
])
def test_check_reports_a_bad_model_at_its_line(tmp_path, src, old, new, at, what):
    p = edit(tmp_path, src, old, new)
    r = easc("check", p)
    assert r.returncode == 1, r.stdout
    line = line_of(p, at)
    assert re.search(rf"{re.escape(str(p))}:{line}:\d+: error\[E\d+\]", r.stderr), r.stderr
    assert what in r.stderr, r.stderr
    out = tmp_path / "out"
    assert easc("run", p, "-o", out).returncode == 1 and not out.exists()


def test_an_unreachable_pose_is_refused_naming_the_waypoint(tmp_path):
    p = edit(tmp_path, "arm-cartesian.yaml", "pose: [0.45 m, 0.15 m, 0.45 m]", "pose: [2 m, 0 m, 0.5 m]")
    out = tmp_path / "out"
    r = easc("run", p, "-o", out)
    assert r.returncode == 1 and not out.exists()
    assert "waypoints[0].pose" in r.stderr and "inverse kinematics did not reach [2, 0, 0.5] m" in r.stderr, r.stderr


def test_an_obstacle_on_a_point_mass_plant_is_refused(tmp_path):
    text = (EXAMPLES / "paper-ideal.yaml").read_text()
    p = tmp_path / "wall.yaml"
    p.write_text(re.sub(r"(kind: plant\n\s+params: \{)", r"\1 obstacle_size: [1 m, 1 m, 1 m],", text, count=1))
    assert "obstacle_size" in p.read_text()
    r = easc("check", p)
    assert r.returncode == 1 and "obstacle_size" in r.stderr, r.stderr
