"""The configuration is nested by the paper's blocks with the model language's names
(issue 10): summary.json's `parameters` mirror the model file, the model's `rates.sequence`
is the rate the simulated sequence layer runs at, and a bad rate is refused naming the key."""

from __future__ import annotations

import json
import math

import pytest

from conftest import EXAMPLES, assert_clean, run


def _run(tmp_path, name: str, text: str, allowed=(0,)):
    model = tmp_path / f"{name}.yaml"
    model.write_text(text)
    out = tmp_path / f"{name}-out"
    proc = run(["run", model, "--out", out], timeout=120)
    assert_clean(proc, allowed=allowed)
    return proc, out


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def test_parameters_mirror_the_model_file(easc_bin, tmp_path):
    """paper-friction.yaml's values, at the model language's paths (SI units)."""
    _, out = _run(tmp_path, "friction", (EXAMPLES / "paper-friction.yaml").read_text())
    s = _summary(out)
    p = s["parameters"]
    assert p["name"] == "friction" and p["duration"] == 3.0
    assert p["rates"] == {"loop": 0.001, "sequence": 0.001}
    assert p["plant"]["mass"] == [1.0] and p["plant"]["damping"] == [3.0]
    est = p["easc"]["energy_estimator"]
    assert est["budget"] == "lockstep" and est["robot_model"]["damping"] == [1.0]
    assert est["lc_model"]["kp"] == [400.0] and est["lc_model"]["force_limit"] == [None]
    sc = p["easc"]["setpoint_computing"]
    assert sc["start"] == [0.0] and sc["waypoints"] == [{"goal": [1.0], "duration": 1.0}]
    assert sc["goal_tolerance"] == 0.01 and sc["profile"] == "linear"
    assert sc["adaptation"] == {"policy": "none"}
    lc = p["loop_controller"]
    assert lc["kinetic_mass"] == [1.0] and lc["control_law"]["kd"] == [40.0]
    assert lc["energy_tank"]["initial"] == 0.0
    assert p["environment"] is None
    # every numeric parameter has its unit, at the same path
    units = s["units"]["parameters"]
    assert units["plant.mass"] == "kg" and units["loop_controller.energy_tank.initial"] == "J"
    assert units["rates.sequence"] == "s"


def test_the_models_sequence_rate_is_the_simulated_one(easc_bin, tmp_path):
    """rates.sequence = 10 ms: without adaptation the EaSC's output does not depend on the
    feedback, so the run is the 1 ms one to the bit; with adaptation the sequence layer sees
    the tank 10 ticks late and the run differs, its ledger still closing exactly."""
    text = (EXAMPLES / "paper-friction.yaml").read_text()
    assert "sequence: 1 ms" in text
    _, one = _run(tmp_path, "f1", text)
    _, ten = _run(tmp_path, "f10", text.replace("sequence: 1 ms", "sequence: 10 ms"))
    assert _summary(ten)["parameters"]["rates"]["sequence"] == 0.01
    assert (ten / "timeseries.csv").read_text() == (one / "timeseries.csv").read_text()

    text = (EXAMPLES / "paper-adapted.yaml").read_text()
    _, one = _run(tmp_path, "a1", text)
    _, ten = _run(tmp_path, "a10", text.replace("sequence: 1 ms", "sequence: 10 ms"))
    f1, f10 = _summary(one)["figures"], _summary(ten)["figures"]
    assert f1["ticks"] == f10["ticks"]
    assert f10["e_tank_final_J"] != f1["e_tank_final_J"]
    assert f10["tank_fault"] == 0.0
    assert math.isclose(f10["e_tank_final_J"], f10["budget_sent_J"] - f10["energy_exchanged_J"],
                        rel_tol=0, abs_tol=1e-9)


@pytest.mark.parametrize("rate", ["2.5 ms", "0.5 ms", "200 s"])
def test_a_sequence_rate_that_is_no_whole_multiple_is_refused_naming_the_key(easc_bin, tmp_path, rate):
    text = (EXAMPLES / "paper-ideal.yaml").read_text().replace("sequence: 1 ms", f"sequence: {rate}")
    proc, out = _run(tmp_path, "bad", text, allowed=(1,))
    assert "rates.sequence" in proc.stderr, proc.stderr
    assert not out.exists()
