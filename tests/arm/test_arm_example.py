"""The arm scenarios of issue 11 as docs/arm.md runs them: the example binary of easc-mujoco
(`cargo run --release --features easc-mujoco/mujoco --example arm -- <scenario> <dir>`),
its files, the claims of each scenario read back from them, and its refusals.
Needs `eval "$(bash scripts/setup-mujoco.sh)"`.
"""

import csv
import json
import os
import subprocess

import pytest

from armrun import ROOT, example


if not os.environ.get("MUJOCO_DYNAMIC_LINK_DIR"):
    pytest.skip("MuJoCo not set up (eval \"$(bash scripts/setup-mujoco.sh)\")", allow_module_level=True)

# the obstacle scenario's stated bounds (docs/arm.md)
DETECTION_DELAY_S = 0.05
CONTACT_ENERGY_LIMIT_J = 0.5


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("arm")
    out = {}
    for name in ("ideal", "payload", "adapted", "obstacle", "cartesian"):
        d = base / name
        p = example(str(ROOT / "examples" / f"arm-{name}.yaml"), str(d))
        assert p.returncode == 0, p.stderr
        out[name] = d
    return out


def summary(d):
    return json.loads((d / "summary.json").read_text())


def rows(d, name):
    with open(d / name) as f:
        return list(csv.DictReader(f))


def test_ideal_and_payload(runs):
    si, sp = summary(runs["ideal"]), summary(runs["payload"])
    fi, fp = si["figures"], sp["figures"]
    # ideal: the physical system is the model, the tank stays at zero in the window
    assert abs(fi["e_tank_min_window_J"]) < 1e-9 and abs(fi["e_tank_max_window_J"]) < 1e-9
    assert fi["goal_reached_s"] is not None and fi["final_position_error_m"] < 1e-3
    assert si["events"] == []
    # payload: the same budget, the tank negative, the arm behind the model
    assert fp["budget_sent_J"] == pytest.approx(fi["budget_sent_J"], rel=1e-12)
    assert fp["e_tank_min_window_J"] < -0.3
    assert fp["max_model_deviation_m"] > 10 * max(fi["max_model_deviation_m"], 1e-4)
    assert any(e["kind"] == "fault" for e in sp["events"])
    # the tank is budget − exchange, to the ledger's rounding
    assert fp["e_tank_end_window_J"] == pytest.approx(
        fp["budget_sent_J"] - fp["energy_exchanged_in_window_J"], abs=1e-6)
    # the files: 3001 ticks of 7 joints from the SRDF's default to the URDF's range centre
    ts = rows(runs["payload"], "timeseries.csv")
    assert len(ts) == 3001 and "x_6" in ts[0] and "x_7" not in ts[0]
    goal = sp["move"]["goal_rad"]
    assert goal == pytest.approx([0, 0, 0, -1.5708, 0, 1.8675, 0])
    assert sp["move"]["start_rad"] == pytest.approx([0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398])
    err = sum((float(ts[-1][f"x_{i}"]) - goal[i]) ** 2 for i in range(7)) ** 0.5
    assert err == pytest.approx(fp["final_position_error_m"], rel=1e-9)
    ee = rows(runs["payload"], "end_effector.csv")
    assert len(ee) == 3001
    assert 0.03 < float(ee[-1]["z"]) - float(ee[0]["z"]) < 0.1


def test_adapted_keeps_the_tank_non_negative_and_reaches_the_goal(runs):
    s = summary(runs["adapted"])
    assert s["adaptation"] == "tank_servo" and s["budget"] == "preview"
    ts = rows(runs["adapted"], "timeseries.csv")
    assert min(float(r["E_tank"]) for r in ts) >= 0.0
    assert s["figures"]["goal_reached_s"] is not None
    assert min(float(r["rate"]) for r in ts) < 0.2
    # the payload run, same plan without time scaling, goes negative
    assert summary(runs["payload"])["figures"]["e_tank_min_window_J"] < -0.3


def test_obstacle_contact_detected_reported_and_bounded(runs):
    d = runs["obstacle"]
    s = summary(d)
    ee = rows(d, "end_effector.csv")
    first = next(float(r["t"]) for r in ee if int(r["contacts"]) > 0)
    contact = [e for e in s["events"] if e["kind"] == "contact"]
    assert contact, s["events"]
    assert first <= contact[0]["t_s"] <= first + DETECTION_DELAY_S
    assert s["contact"]["first_contact_s"] == pytest.approx(first)
    assert s["reaction"] == "back_off"
    assert s["contact"]["reaction_s"] == pytest.approx(contact[0]["t_s"] + s["move"]["period_s"])
    e_max = max(float(r["contact_energy"]) for r in ee)
    assert 0 < e_max < CONTACT_ENERGY_LIMIT_J
    assert e_max == pytest.approx(s["contact"]["max_energy_into_contact_J"])
    assert int(ee[-1]["contacts"]) == 0
    # after the reaction: no budget, the window closed
    ts = rows(d, "timeseries.csv")
    after = [r for r in ts if float(r["t"]) >= s["contact"]["reaction_s"] - 1e-9]
    assert after and all(float(r["dH_budget"]) == 0.0 and r["in_window"] in ("0", "false") for r in after)


def test_cartesian_waypoint(runs):
    s = summary(runs["cartesian"])
    assert len(s["plan"]) == 2 and "Cartesian" in s["plan"][0]["waypoint"]
    assert s["plan"][0]["pose_m"] == [0.45, 0.15, 0.45] and s["plan"][1]["pose_m"] is None
    assert s["figures"]["budget_sent_J"] == pytest.approx(s["preview_budget_J"], rel=1e-6)
    assert s["figures"]["goal_reached_s"] is not None


def test_a_preset_name_is_its_model_file(runs, tmp_path):
    p = example("obstacle", str(tmp_path / "obstacle"))
    assert p.returncode == 0, p.stderr
    assert summary(tmp_path / "obstacle") == summary(runs["obstacle"])


def test_refusals_are_clear(tmp_path):
    p = example(str(tmp_path / "none.yaml"), str(tmp_path / "x"))
    assert p.returncode == 1 and "none.yaml" in p.stderr and not (tmp_path / "x").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "examples" / "arm-ideal.yaml").read_text().replace("robot: panda", "robot: ur5"))
    p = example(str(bad), str(tmp_path / "x"))
    assert p.returncode == 1 and "E109" in p.stderr and not (tmp_path / "x").exists()
    p = example("sideways", str(tmp_path / "x"))
    assert p.returncode in (1, 2) and "ideal, payload, adapted, obstacle, cartesian" in p.stderr
    assert not (tmp_path / "x").exists()
    p = example("ideal")
    assert p.returncode == 2 and "usage" in p.stderr
    blocker = tmp_path / "file"
    blocker.write_text("")
    p = example("ideal", str(blocker / "out"))
    assert p.returncode == 1 and str(blocker) in p.stderr


def plotting_python():
    """A Python with matplotlib for scripts/plot_arm.py (the arm venv has none)."""
    import shutil
    import sys

    for exe in (sys.executable, shutil.which("python3")):
        if exe and subprocess.run([exe, "-c", "import matplotlib"], capture_output=True).returncode == 0:
            return exe
    return None


def test_figures_script(runs, tmp_path):
    exe = plotting_python()
    if exe is None:
        pytest.skip("no Python with matplotlib for scripts/plot_arm.py")
    base = runs["ideal"].parent
    img = tmp_path / "img"
    p = subprocess.run([exe, str(ROOT / "scripts" / "plot_arm.py"), str(base), str(img)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for name in ("ideal", "payload", "adapted", "obstacle", "cartesian"):
        png = img / f"arm-{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    # a folder without the runs is refused, naming what is missing
    p = subprocess.run([exe, str(ROOT / "scripts" / "plot_arm.py"), str(tmp_path / "none"), str(img)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "ideal/summary.json" in p.stderr
