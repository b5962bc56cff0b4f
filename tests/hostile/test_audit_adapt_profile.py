"""The guaranteed adaptation's claim (docs/adaptation.md: E_tank >= -1 % of the preview budget
and the goal reached, for speeds up to 3 m/s, real friction up to 10x the model's, masses
0.2-20 kg, periods 0.1-10 ms, sequence rates down to 1/10) with every profile of the model
language, at points between the committed sweep's grid levels and at its corners.

Found by the audit, fixed in easc-core: with `profile: minimum_jerk` (a plan that brakes to rest)
the law raised the rate steeply near the plan's end while the robot, following with the loop's
lag, carried more kinetic energy than the model at the same phase; the plan then took the model's
kinetic energy back faster than the robot returned it, and the tank fell to -5 % .. -63 % of the
budget (the first four minimum-jerk points below were -6.0, -5.1, -6.8 and -7.0 %). The law now
does not raise the rate while the plan brakes, and its kinetic reserve counts a robot that
follows the setpoint more closely than the model."""

import json
import re
import sys

import pytest

from conftest import ROOT, run

sys.path.insert(0, str(ROOT / "bench"))
import adapt_envelope as ae  # noqa: E402

POINTS = [
    # speed [m/s], friction ratio, mass [kg], period [ms], divider
    (1.0, 6.0, 10.0, 1.0, 1),
    (1.0, 6.0, 10.0, 5.0, 9),
    (0.98, 5.958, 11.613, 4.925, 9),
    (0.478, 5.695, 10.024, 1.518, 4),
    (1.0, 1.0, 10.0, 10.0, 4),  # heavy cart, slow loop: minimum jerk was -63 %
    (2.2, 1.3, 17.0, 6.5, 3),
    (0.4, 2.5, 0.5, 0.3, 7),
    (3.0, 10.0, 20.0, 10.0, 10),
    (0.3, 10.0, 0.2, 0.1, 10),
    (3.0, 1.0, 0.2, 10.0, 1),
]


def _run_and_check_the_tank(text: str, tmp_path) -> dict:
    """`easc run` of the model `text`; asserts the claim E_tank >= -1 % of the preview budget
    and returns the summary's figures."""
    model = tmp_path / "m.yaml"
    model.write_text(text)
    p = run(["run", model, "-o", tmp_path / "out"], timeout=110)
    assert p.returncode == 0, p.stderr
    fig = json.loads((tmp_path / "out" / "summary.json").read_text())["figures"]
    budget = fig["preview_budget_J"]
    e_min = min(fig["e_tank_min_window_J"], fig["e_tank_min_after_J"])
    assert budget > 0
    assert e_min >= -0.01 * budget, f"min E_tank {e_min} J = {e_min / budget:.2%} of {budget} J"
    return fig


@pytest.mark.parametrize("profile", ae.PROFILES)
@pytest.mark.parametrize("point", POINTS, ids=lambda p: "v{}-r{}-m{}-T{}-d{}".format(*p))
def test_guaranteed_holds_with_every_profile(easc_bin, tmp_path, point, profile):
    v, rho, m, t_ms, d = point
    text = ae.model_text("guaranteed", v, rho, m, t_ms, d, 1, profile)
    assert f"profile: {profile}" in text
    fig = _run_and_check_the_tank(text, tmp_path)
    # the run lasts 3 + 1.5 rho s (bench/adapt_envelope.py); the plan 1 s
    assert fig["goal_reached_s"] is not None
    assert 1.0 <= fig["goal_reached_s"] < 3.0 + 1.5 * rho


def test_the_profile_is_named_when_unknown():
    with pytest.raises(SystemExit, match="unknown profile 'trapezoid'"):
        ae.model_text("guaranteed", 1.0, 1.0, 1.0, 1.0, 1, 1, "trapezoid")


@pytest.mark.xfail(strict=True, reason="docs/adaptation.md: a linear plan that reverses at a "
                   "waypoint is not held (the prediction credits savings that build up later)")
def test_guaranteed_on_a_linear_plan_that_reverses(easc_bin, tmp_path):
    """Out and back (goal, then 0 m), 1 m/s, 6x friction, 10 kg, 1 ms: -1.03 % of the budget
    (measured), just past the claim's -1 %. Fails (xfail turns to a failure) once it holds."""
    text = ae.model_text("guaranteed", 1.0, 6.0, 10.0, 1.0, 1, 1, "linear")
    one = re.search(r"waypoints: \[\{ goal: (\S+) m, duration: 1 s \}\]", text)
    assert one, text
    text = text.replace(one.group(0), one.group(0)[:-1] + ", { goal: 0 m, duration: 1 s }]")
    _run_and_check_the_tank(text, tmp_path)
