"""The guaranteed adaptation's claim (docs/adaptation.md: E_tank >= -1 % of the preview budget
and the goal reached, for speeds up to 3 m/s, real friction up to 10x the model's, masses
0.2-20 kg, periods 0.1-10 ms, sequence rates down to 1/10) at points inside the envelope that the
committed sweep does not sample: the minimum-jerk profile (the sweep only runs the linear one)
and values between its grid levels.

Found by the audit (not fixed): with `profile: minimum_jerk` the law raised the rate steeply near the plan's
end (the remaining modelled losses go to 0, so its bound goes to infinity) while the robot, still
moving at the old rate, carried more kinetic energy than the model's at the same phase; the plan
then took the model's kinetic energy back faster than the robot returned it, and the tank fell
to -6 % .. -7 % of the budget (e.g. v = 1 m/s, friction 6x, m = 10 kg, T = 1 ms, d = 1)."""

import json
import sys

import pytest

from conftest import ROOT, run

sys.path.insert(0, str(ROOT / "bench"))
import adapt_envelope as ae  # noqa: E402

# Not fixed: a rise of the rate held while the robot carries more kinetic energy than
# (1 + margin) r^2 K_model (tried in the audit) removes these dips, but also pins the rate of a
# heavy cart at T = 10 ms on the linear profile (m = 20 kg, friction 1x) near min_rate so
# that three points of the committed grid no longer reach the goal; a rule for "the plan
# brakes to rest" that tells the two apart was not found in the time.
DIP = pytest.mark.xfail(strict=True, reason="audit: guaranteed law dips to -1.5 %..-7 % of the "
                        "budget on a minimum-jerk plan (rate raced up near the plan's end); not fixed")

POINTS = [
    # speed [m/s], friction ratio, mass [kg], period [ms], divider; measured min E_tank
    pytest.param((1.0, 6.0, 10.0, 1.0, 1), marks=DIP),  # -6.0 % of the budget
    pytest.param((1.0, 6.0, 10.0, 5.0, 9), marks=DIP),  # -5.1 %
    pytest.param((0.98, 5.958, 11.613, 4.925, 9), marks=DIP),  # -6.8 %
    pytest.param((0.478, 5.695, 10.024, 1.518, 4), marks=DIP),  # -7.0 %
    (3.0, 10.0, 20.0, 10.0, 10),  # holds (0.0 %)
    (0.3, 10.0, 0.2, 0.1, 10),  # holds
]


@pytest.mark.parametrize("point", POINTS, ids=lambda p: "v{}-r{}-m{}-T{}-d{}".format(*p))
def test_guaranteed_holds_with_minimum_jerk(easc_bin, tmp_path, point):
    v, rho, m, t_ms, d = point
    text = ae.model_text("guaranteed", v, rho, m, t_ms, d, 1)
    assert "profile: linear" in text
    model = tmp_path / "m.yaml"
    model.write_text(text.replace("profile: linear", "profile: minimum_jerk"))
    p = run(["run", model, "-o", tmp_path / "out"], timeout=110)
    assert p.returncode == 0, p.stderr
    fig = json.loads((tmp_path / "out" / "summary.json").read_text())["figures"]
    budget = fig["preview_budget_J"]
    e_min = min(fig["e_tank_min_window_J"], fig["e_tank_min_after_J"])
    assert budget > 0
    assert e_min >= -0.01 * budget, f"min E_tank {e_min} J = {e_min / budget:.2%} of {budget} J"
    assert fig["goal_reached_s"] is not None
