"""Model files (easc-model) from Python."""

import os

import numpy as np
import pytest

import easc

EXAMPLES = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
needs_examples = pytest.mark.skipif(
    not os.path.exists(os.path.join(EXAMPLES, "paper-ideal.yaml")), reason="no example models")


@needs_examples
@pytest.mark.parametrize("which", ["ideal", "friction", "adapted"])
def test_paper_models_equal_builtin_scenarios(which):
    m = easc.load_model(os.path.join(EXAMPLES, f"paper-{which}.yaml"))
    assert m.scenario == easc.ScenarioConfig.paper(which)
    assert m.loop_period == m.scenario.period
    assert m.dir == EXAMPLES


@needs_examples
def test_n_dof_model_runs():
    path = os.path.join(EXAMPLES, "planar-2dof-wall.yaml")
    if not os.path.exists(path):
        pytest.skip("no 2-DOF example")
    cfg = easc.load_model(path).scenario
    cols, s = easc.simulate(cfg)
    assert cols["x"].shape == (cfg.ticks, cfg.dof)
    assert np.isfinite(cols["E_tank"]).all()


def test_bad_model_raises_model_error_with_diagnostics(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("easc: 1\nname: x\ndimension: 1\nrates: { loop: -1 ms, sequence: 1 ms }\n")
    with pytest.raises(easc.ModelError) as ei:
        easc.load_model(p)
    e = ei.value
    assert isinstance(e, ValueError)
    assert e.diagnostics and all(d["file"] == str(p) for d in e.diagnostics)
    assert all(d["line"] >= 1 and d["code"] for d in e.diagnostics)
    assert str(p) in str(e)


def test_missing_file():
    # the OSError Python raises for the path, not a model diagnostic
    with pytest.raises(FileNotFoundError, match="/nonexistent/model.yaml"):
        easc.load_model("/nonexistent/model.yaml")


def test_load_model_str_round_trip():
    if not os.path.exists(os.path.join(EXAMPLES, "paper-friction.yaml")):
        pytest.skip("no example models")
    with open(os.path.join(EXAMPLES, "paper-friction.yaml")) as f:
        m = easc.load_model_str(f.read(), "friction.yaml")
    assert m.scenario == easc.ScenarioConfig.paper("friction")
    assert m.dir is None
