"""Hostile cases for `easc plan` (docs/plan.md): bad limits in the model's `safety:` section,
bad flags and unwritable outputs give a clear error naming the key (exit 2) and write nothing;
a valid model gives go (0) or no-go (1) with figures that agree with each other."""

from __future__ import annotations

import json

import pytest

from conftest import EXAMPLES, assert_clean, run

SAFETY = """safety:
  moving_mass: 1 kg
  body_regions: { hand: 1.0 J, upper_arm: 1.5 J }
  battery: 10 J
  max_power: 100 W
"""


def with_safety(model_text, block: str) -> str:
    text = model_text("plan-go")
    assert SAFETY in text
    return text.replace(SAFETY, block)


BAD = [
    ("safety:\n  body_regions: { hand: -1 J }\n", "safety.body_regions.hand"),
    ("safety:\n  body_regions: { hand: 0 J }\n", "safety.body_regions.hand"),
    ("safety:\n  body_regions: { hand: 1 }\n", "safety.body_regions.hand"),
    ("safety:\n  body_regions: { hand: 1 kg }\n", "safety.body_regions.hand"),
    ("safety:\n  body_regions: { hand: .nan J }\n", "safety.body_regions.hand"),
    ("safety:\n  body_regions: [1 J, 2 J]\n", "safety.body_regions"),
    ("safety:\n  battery: -5 J\n", "safety.battery"),
    ("safety:\n  battery: 1e400 J\n", "safety.battery"),
    ("safety:\n  max_power: 0 W\n", "safety.max_power"),
    ("safety:\n  max_power: 5 J\n", "safety.max_power"),
    ("safety:\n  moving_mass: -1 kg\n", "safety.moving_mass"),
    ("safety:\n  moving_mas: 1 kg\n", "safety.moving_mas"),
    ("safety: 3\n", "safety"),
]


@pytest.mark.parametrize("block,key", BAD, ids=[k + str(i) for i, (_, k) in enumerate(BAD)])
def test_bad_limits_are_refused_by_name_and_nothing_is_written(easc_bin, model_text, tmp_path, block, key):
    m = tmp_path / "m.yaml"
    m.write_text(with_safety(model_text, block))
    out = tmp_path / "plan.json"
    p = run(["plan", m, "--json", out])
    assert_clean(p, allowed=(2,))
    assert key in p.stderr, p.stderr
    assert "m.yaml" in p.stderr
    assert not out.exists()


@pytest.mark.parametrize("speed", ["0", "-1", "nan", "inf", "1e9", "0.0001"])
def test_bad_speed_scales_are_refused(easc_bin, tmp_path, speed):
    out = tmp_path / "plan.json"
    p = run(["plan", EXAMPLES / "plan-go.yaml", "--speed", speed, "--json", out])
    assert_clean(p, allowed=(2,))
    assert "speed" in p.stderr
    assert not out.exists()


def test_an_unwritable_json_path_is_an_error(easc_bin, tmp_path):
    p = run(["plan", EXAMPLES / "plan-go.yaml", "--json", tmp_path / "no" / "such" / "dir.json"])
    assert_clean(p, allowed=(2,))
    assert "cannot write" in p.stderr


def test_a_model_without_limits_is_go_and_its_figures_add_up(easc_bin, tmp_path):
    out = tmp_path / "plan.json"
    p = run(["plan", EXAMPLES / "paper-ideal.yaml", "--json", out])
    assert_clean(p, allowed=(0,))
    assert "no limits declared" in p.stdout
    js = json.loads(out.read_text())
    assert js["go"] is True and js["violations"] == []
    # the paper's plan: ≈ 1 J of friction (1 N·s/m at 1 m/s for 1 s) and the ≈ ½ J of
    # kinetic energy the cart still has at the end of the plan
    assert abs(js["total_budget_J"] - 1.5) < 0.05
    assert js["energy_drawn_J"] >= js["total_budget_J"]


def test_a_tight_battery_is_no_go_naming_the_segment(easc_bin, model_text, tmp_path):
    m = tmp_path / "m.yaml"
    m.write_text(with_safety(model_text, "safety:\n  battery: 2 J\n"))
    out = tmp_path / "plan.json"
    p = run(["plan", m, "--json", out])
    assert_clean(p, allowed=(1,))
    js = json.loads(out.read_text())
    v = js["violations"]
    assert [x["limit"] for x in v] == ["battery"]
    # the first leg draws less than 2 J, the whole plan more: the second leg runs it out
    assert v[0]["segment"] == 1
    assert js["segments"][0]["budget_J"] < 2.0 < js["energy_drawn_J"]
    assert v[0]["value"] == js["energy_drawn_J"]
    assert "NO-GO: segment 1: battery" in p.stderr
