"""Hostile values for the physical-system `type:` of a plant / robot model (issue 10's new
plant kinds): every case is refused with its code at the place it is written (exit 1), never
run as another plant, never a crash."""

from __future__ import annotations

import re

import pytest

from conftest import EXAMPLES, assert_clean, run

SPRING = (EXAMPLES / "mass-spring-damper.yaml").read_text()

# (what the plant's `stiffness: 30 N/m` line becomes, the code `easc check` must report)
CASES = [
    ("stiffness: -30 N/m", "E105"),
    ("stiffness: .nan", "E104"),
    ("stiffness: 1e300 N/m", "E105"),
    ("stiffness: 30 kg", "E102"),
    ("stiffness: [30 N/m, 1 N/m]", "E107"),
    ("stiffness: 30 N/m\n      integrator: exact_zoh", "E004"),
    ("position: 0.5 m", "E003"),  # the plant's stiffness removed
]


def _model(tmp_path, text):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("line,code", CASES, ids=[c[1] + "-" + str(i) for i, c in enumerate(CASES)])
def test_bad_spring_values_are_refused_where_written(tmp_path, line, code):
    assert SPRING.count("      stiffness: 30 N/m\n") == 1
    text = SPRING.replace("      stiffness: 30 N/m\n", f"      {line}\n", 1)
    p = _model(tmp_path, text)
    proc = run(["check", p])
    assert_clean(proc, allowed=(1,))
    assert f"error[{code}]" in proc.stderr, proc.stderr
    # the first error points into the plant's params block (lines of `cart:`)
    first = re.search(r"m\.yaml:(\d+):\d+: error", proc.stderr)
    cart = text[: text.index("  cart:")].count("\n") + 1
    assert first and int(first.group(1)) > cart, proc.stderr


@pytest.mark.parametrize("kind", ["velocity_source", "pendulum", "MASS_DAMPER", "1"])
def test_wrong_or_unknown_type_is_a_bad_choice(tmp_path, kind):
    text = SPRING.replace("      type: mass_spring_damper\n", f"      type: {kind}\n", 1)
    proc = run(["check", _model(tmp_path, text)])
    assert_clean(proc, allowed=(1,))
    assert "error[E005]" in proc.stderr or "error[E002]" in proc.stderr, proc.stderr


def test_run_runs_the_spring_as_a_spring(tmp_path):
    out = tmp_path / "o"
    proc = run(["run", _model(tmp_path, SPRING), "--out", out])
    assert_clean(proc, allowed=(0,))
    text = (out / "summary.json").read_text()
    assert '"type": "mass_spring_damper"' in text and '"stiffness": [\n' in text, text
