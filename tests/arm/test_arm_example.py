"""The arm scenarios of issue 11 as docs/arm.md runs them: the example binary of easc-mujoco
(`cargo run --release -p easc-mujoco --features mujoco --example arm -- ideal|payload <dir>`),
its files and figures, and its refusals. Needs `eval "$(bash scripts/setup-mujoco.sh)"`.
"""

import csv
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

if not os.environ.get("MUJOCO_DYNAMIC_LINK_DIR"):
    pytest.skip("MuJoCo not set up (eval \"$(bash scripts/setup-mujoco.sh)\")", allow_module_level=True)


def arm(*args, timeout=600):
    cmd = ["cargo", "run", "-q", "--release", "-p", "easc-mujoco", "--features", "mujoco",
           "--example", "arm", "--", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def figures(d):
    return json.loads((d / "summary.json").read_text())["figures"]


def test_ideal_and_payload_runs(tmp_path):
    ideal, payload = tmp_path / "ideal", tmp_path / "payload"
    for name, d in (("ideal", ideal), ("payload", payload)):
        p = arm(name, str(d))
        assert p.returncode == 0, p.stderr
    fi, fp = figures(ideal), figures(payload)
    # ideal: the physical system is the model, the tank stays at zero in the window
    assert abs(fi["e_tank_min_window_J"]) < 1e-9 and abs(fi["e_tank_max_window_J"]) < 1e-9
    assert fi["goal_reached_s"] is not None and fi["final_position_error_m"] < 1e-3
    # payload: the same budget, more energy exchanged, the tank negative, the arm behind
    assert fp["budget_sent_J"] == pytest.approx(fi["budget_sent_J"], rel=1e-12)
    assert fp["energy_exchanged_in_window_J"] > fi["energy_exchanged_in_window_J"] + 1.0
    assert fp["e_tank_end_window_J"] < -1.0
    assert fp["goal_reached_s"] is None and fp["max_model_deviation_m"] > 0.01
    # the tank is budget − exchange, to the ledger's rounding
    assert fp["e_tank_end_window_J"] == pytest.approx(
        fp["budget_sent_J"] - fp["energy_exchanged_in_window_J"], abs=1e-6)
    # the files: 3001 ticks of 7 joints, the end effector's path
    with open(payload / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3001 and "x_6" in rows[0] and "x_7" not in rows[0]
    # the joint angles end off the goal by the summary's final error (Euclidean, the lag)
    goal = json.loads((payload / "summary.json").read_text())["move"]["goal_rad"]
    err = sum((float(rows[-1][f"x_{i}"]) - goal[i]) ** 2 for i in range(7)) ** 0.5
    assert err == pytest.approx(fp["final_position_error_m"], rel=1e-9) and err > 0.01
    with open(payload / "end_effector.csv") as f:
        ee = list(csv.DictReader(f))
    assert len(ee) == 3001
    # the move lifts the hand by ~0.15 m
    assert 0.05 < float(ee[-1]["z"]) - float(ee[0]["z"]) < 0.5


def test_refusals_are_clear(tmp_path):
    p = arm("sideways", str(tmp_path / "x"))
    assert p.returncode in (1, 2) and "ideal or payload" in p.stderr
    assert not (tmp_path / "x").exists()
    p = arm("ideal")
    assert p.returncode == 2 and "usage" in p.stderr
    blocker = tmp_path / "file"
    blocker.write_text("")
    p = arm("ideal", str(blocker / "out"))
    assert p.returncode == 1 and str(blocker) in p.stderr
