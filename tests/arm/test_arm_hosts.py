"""The `easc` command hosting the MuJoCo arm (issue 11, "every host runs them"): the model files
examples/arm-*.yaml through `easc check`, `easc run` and `easc diagram` of an easc built with
the cargo feature `mujoco` (EASC_ARM_BIN; scripts/test-all.sh builds it). Needs
`eval "$(bash scripts/setup-mujoco.sh)"`.
"""

import json
import os
import re

import pytest

from armrun import EXAMPLES, easc


if not os.environ.get("MUJOCO_DYNAMIC_LINK_DIR"):
    pytest.skip("MuJoCo not set up (eval \"$(bash scripts/setup-mujoco.sh)\")", allow_module_level=True)



def figures(d):
    return json.loads((d / "summary.json").read_text())["figures"]


def edit(tmp_path, src, old, new, count=1):
    text = (EXAMPLES / src).read_text()
    assert text.count(old) >= count, old
    p = tmp_path / src
    p.write_text(text.replace(old, new, count))
    return p


def line_of(path, pattern, nth=0):
    lines = [i + 1 for i, l in enumerate(path.read_text().splitlines()) if re.search(pattern, l)]
    return lines[nth]


def test_check_and_diagram_of_both_examples():
    for f in ("arm-ideal.yaml", "arm-payload.yaml"):
        p = easc("check", EXAMPLES / f)
        assert p.returncode == 0, p.stderr
        assert "dimension 7" in p.stdout
        d = easc("diagram", EXAMPLES / f)
        assert d.returncode == 0, d.stderr
        assert d.stdout.startswith("digraph") and '"arm"' in d.stdout


def test_run_ideal_and_payload(tmp_path):
    ideal, payload = tmp_path / "ideal", tmp_path / "payload"
    for f, d in (("arm-ideal.yaml", ideal), ("arm-payload.yaml", payload)):
        p = easc("run", EXAMPLES / f, "-o", d)
        assert p.returncode == 0, p.stderr
    fi, fp = figures(ideal), figures(payload)
    # ideal: the robot model is the physical system, so the budget is what the arm takes
    assert abs(fi["e_tank_min_window_J"]) < 1e-9 and abs(fi["e_tank_max_window_J"]) < 1e-9
    assert fi["budget_sent_J"] > 1.0
    assert fi["goal_reached_s"] is not None and fi["final_position_error_m"] < 0.01
    # payload: the same budget (the planner's model is unchanged) ...
    assert fp["budget_sent_J"] == pytest.approx(fi["budget_sent_J"], rel=1e-12)
    # ... the arm takes more than it: the tank goes negative in the window and the arm lags
    assert fp["e_tank_min_window_J"] < -0.5
    assert fp["goal_reached_s"] is None or fp["goal_reached_s"] > fi["goal_reached_s"]
    # the ledger: E_tank = Σ budget − Σ ΔH_ex (initial 0)
    for f in (fi, fp):
        assert f["e_tank_final_J"] == pytest.approx(
            f["budget_sent_J"] - f["energy_exchanged_J"], abs=1e-9)
    s = json.loads((payload / "summary.json").read_text())
    assert s["dimension"] == 7


def test_realtime_hosts_the_arm_with_the_same_budget(tmp_path):
    """`easc run --realtime`: MuJoCo as the executor's hardware, the same layers, so the same
    budget (from the same robot model) as the simulation."""
    sim, rt = tmp_path / "sim", tmp_path / "rt"
    assert easc("run", EXAMPLES / "arm-ideal.yaml", "-o", sim).returncode == 0
    r = easc("run", EXAMPLES / "arm-ideal.yaml", "--realtime", "-o", rt, timeout=120)
    assert r.returncode in (0, 1), r.stderr  # 1: a timing problem on a loaded machine
    m = re.search(r"budget sent ([0-9.]+) J", r.stdout)
    assert m, r.stdout
    assert float(m.group(1)) == pytest.approx(figures(sim)["budget_sent_J"], abs=2e-6)


def test_a_wrong_joint_count_is_reported_at_the_robot_line(tmp_path):
    p = edit(tmp_path, "arm-ideal.yaml", "robot: panda", "robot: ur5", count=2)
    p.write_text(p.read_text().replace("robot: panda", "robot: ur5"))
    r = easc("check", p)
    assert r.returncode == 1
    for nth in (0, 1):
        line = line_of(p, r"robot: ur5", nth)
        assert re.search(rf"{re.escape(str(p))}:{line}:\d+: error\[E109\].*6 joint DOF", r.stderr), r.stderr
    # run refuses it the same way, before anything is written
    out = tmp_path / "out"
    r = easc("run", p, "-o", out)
    assert r.returncode == 1 and "E109" in r.stderr and not out.exists()


@pytest.mark.parametrize("src,old,new,what", [
    # a point-mass plant under a robot model of the arm: no stack runs the pair
    ("arm-ideal.yaml", "type: mujoco\n      robot: panda\n      position",
     "mass: 1 kg\n      damping: 1 N*s/m\n      position", "robot_model.type"),
    ("arm-payload.yaml", "payload: 2 kg", "payload: -1 kg", "payload"),
])
def test_refusals_name_the_parameter(tmp_path, src, old, new, what):
    p = edit(tmp_path, src, old, new)
    r = easc("run", p, "-o", tmp_path / "out")
    assert r.returncode in (1, 2) and what in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_an_integral_gain_is_refused(tmp_path):
    p = edit(tmp_path, "arm-ideal.yaml", "ki: 0 N/(m*s)", "ki: 5 N/(m*s)")
    r = easc("run", p, "-o", tmp_path / "out")
    assert r.returncode in (1, 2) and "ki" in r.stderr and "gravity compensation" in r.stderr, r.stderr
