"""The loop layer's passivity limiter and battery account, read back from `easc run`'s outputs.

- examples/paper-friction-passivity.yaml: E_tank >= 0 J in every CSV row, the energy the cart
  took (sum of F(k) * (x(k+1) - x(k)), from the CSV's own positions) at most the budget booked;
- examples/paper-ideal-battery.yaml: the account against its closed form from the CSV's dH_ex;
- the paper's outputs unchanged without the blocks; bad values refused naming the parameter.
"""

import csv
import json
import re

import pytest

from conftest import EXAMPLES, ROOT, assert_clean, run


def _run(model, out):
    proc = run(["run", str(model), "-o", str(out)], cwd=str(ROOT))
    assert_clean(proc, allowed=(0,))
    rows = list(csv.DictReader(open(out / "timeseries.csv")))
    summary = json.load(open(out / "summary.json"))
    return rows, summary


def test_friction_with_passivity_keeps_the_tank_at_or_above_zero(easc_bin, tmp_path):
    rows, s = _run(EXAMPLES / "paper-friction-passivity.yaml", tmp_path / "out")
    assert len(rows) == 3001
    tank = [float(r["E_tank"]) for r in rows]
    assert min(tank) >= 0.0
    limited = [int(r["limited"]) for r in rows]
    assert sum(limited) == s["figures"]["passivity_limited_ticks"] > 100
    assert all(float(r["withheld"]) >= 0.0 for r in rows)
    assert s["figures"]["passivity_floor_J"] == 0.0
    assert s["parameters"]["loop_controller"]["passivity"] == {"floor": 0.0}
    # the work of the held force on the cart, from the CSV's positions
    work = sum(float(a["F"]) * (float(b["x"]) - float(a["x"])) for a, b in zip(rows, rows[1:]))
    budget = sum(float(r["dH_budget"]) for r in rows)
    assert work <= budget + 1e-9
    # and the same scenario without the limiter goes below zero by far (paper Fig. 9)
    plain, _ = _run(EXAMPLES / "paper-friction.yaml", tmp_path / "plain")
    assert min(float(r["E_tank"]) for r in plain) < -1.0
    assert "limited" not in plain[0] and "battery" not in plain[0]


def test_battery_account_matches_its_closed_form(easc_bin, tmp_path):
    rows, s = _run(EXAMPLES / "paper-ideal-battery.yaml", tmp_path / "out")
    f = s["figures"]
    p = s["parameters"]["loop_controller"]["battery"]
    eta, initial = p["efficiency"], p["initial"]
    assert (eta, initial, p["capacity"]) == (0.9, 10.0, 20.0)
    dh = [float(r["dH_ex"]) for r in rows]
    drawn = sum(max(0.0, x) for x in dh)
    regen = sum(max(0.0, -x) for x in dh)
    assert f["battery_drawn_J"] == pytest.approx(drawn, abs=1e-12)
    assert f["battery_returned_J"] == pytest.approx(eta * regen, abs=1e-12)
    assert f["battery_remaining_J"] == pytest.approx(initial - drawn + eta * regen, abs=1e-12)
    assert float(rows[-1]["battery"]) == f["battery_remaining_J"]
    # the braking after the plan gives back the cart's kinetic energy less friction: 0.48 J in
    # the tank (the paper reports about 0.7 J with its unpublished gains), times eta here
    after = sum(max(0.0, -float(r["dH_ex"])) for r in rows if r["in_window"] == "0")
    assert 0.45 < after < 0.5
    # the tank's own figures are the paper's ideal run, unchanged by the account
    _, plain = _run(EXAMPLES / "paper-ideal.yaml", tmp_path / "plain")
    for k in ("e_tank_final_J", "energy_exchanged_J", "budget_sent_J"):
        assert f[k] == plain["figures"][k]
    assert not any(k.startswith(("battery_", "passivity_")) for k in plain["figures"])
    assert s["units"]["parameters"]["loop_controller.battery.efficiency"] == "1"
    assert not any(".battery." in k or ".passivity." in k for k in plain["units"]["parameters"])
    assert "battery" not in plain["parameters"]["loop_controller"]


def _edit(stem, block, key, value):
    text = (EXAMPLES / f"{stem}.yaml").read_text()
    head, tail = text.split(f"      {block}:\n")
    tail, n = re.subn(rf"(\b{key}: )[^,}}]+", lambda m: m.group(1) + value, tail, count=1)
    assert n == 1
    return head + f"      {block}:\n" + tail


@pytest.mark.parametrize(
    "stem,block,key,value,named",
    [
        ("paper-ideal-battery", "battery", "efficiency", "1.5", "efficiency"),
        ("paper-ideal-battery", "battery", "efficiency", "0", "efficiency"),
        ("paper-ideal-battery", "battery", "capacity", "-1 J", "capacity"),
        ("paper-ideal-battery", "battery", "initial", "30 J", "battery.initial"),
        ("paper-friction-passivity", "limit", "floor", "0.5 J", "passivity.floor"),
        ("paper-friction-passivity", "limit", "floor", "2e12 J", "floor"),
    ],
)
def test_bad_values_are_refused_naming_the_parameter(easc_bin, tmp_path, stem, block, key, value, named):
    model = tmp_path / "bad.yaml"
    model.write_text(_edit(stem, block, key, value))
    out = tmp_path / "out"
    proc = run(["run", str(model), "-o", str(out)], cwd=str(ROOT))
    assert_clean(proc, allowed=(1, 2))
    assert proc.returncode in (1, 2)
    assert named in proc.stderr, proc.stderr
    assert not out.exists()


def test_the_figure_script_draws_from_easc_outputs(easc_bin, tmp_path):
    pytest.importorskip("matplotlib")
    import subprocess
    import sys

    png = tmp_path / "energy-safety.png"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "scripts" / "energy_safety_figure.py"), "--easc", easc_bin, "-o", str(png)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
