"""The Python host of the MuJoCo arm (issue 11, "every host runs them"): `easc.simulate` of an
arm model file and `easc.sweep` over the arm's payload and joint friction (the parameter
table's keys `plant_payload`, `plant_friction`), in the extension built with easc-python's
cargo feature `mujoco` (scripts/test-all.sh installs it into the arm venv). Each is compared
with `easc-arm run` of the same file, host against host: the same stack (easc_mujoco's
MujocoStack through the one binding, easc_mujoco::host_stack) computes the same doubles, so the
figures and the time series agree exactly. Needs `eval "$(bash scripts/setup-mujoco.sh)"`,
EASC_ARM_BIN, and the featured easc in $EASC_ARM_PYTHON.
"""

import csv
import json

import numpy as np
import pytest

# the arm binary's runner and the skip without MuJoCo (one copy, test_arm_hosts.py's)
from armrun import EXAMPLES, easc

import easc as api

MODELS = ["arm-ideal.yaml", "arm-payload.yaml"]


def ran(tmp_path, model):
    out = tmp_path / model
    p = easc("run", EXAMPLES / model, "-o", out)
    assert p.returncode == 0, p.stderr
    return json.loads((out / "summary.json").read_text())["figures"], out / "timeseries.csv"


def assert_figures_equal(py, cli, what):
    for k, v in cli.items():
        got = py[k]
        if v is None:
            assert got is None or np.isnan(got), f"{what}: {k}: {got} vs None"
        else:
            assert got == pytest.approx(v, rel=1e-12, abs=1e-12), f"{what}: {k}: {got} vs {v}"


@pytest.mark.parametrize("model", MODELS)
def test_simulate_is_easc_run(tmp_path, model):
    cols, summary = api.simulate(EXAMPLES / model)
    figures, timeseries = ran(tmp_path, model)
    assert_figures_equal(summary, figures, model)
    # the time series: every column of the CLI's CSV (17 significant digits: the doubles)
    with open(timeseries) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(cols["t"]) == summary["ticks"]
    for name in ("E_tank", "dH_ex", "dH_budget", "E_kin", "E_pot"):
        np.testing.assert_array_equal(cols[name], [float(r[name]) for r in rows], err_msg=name)
    for j in range(7):
        np.testing.assert_array_equal(cols["x"][:, j], [float(r[f"x_{j}"]) for r in rows])
        np.testing.assert_array_equal(cols["F"][:, j], [float(r[f"F_{j}"]) for r in rows])


def test_simulate_of_the_loaded_model_at_its_rates():
    # the path form is load_model(path).scenario at the model's divider
    m = api.load_model(EXAMPLES / "arm-payload.yaml")
    assert m.scenario.to_dict()["dof"] == 7
    a = api.simulate(m.scenario, m.divider)[1]
    b = api.simulate(str(EXAMPLES / "arm-payload.yaml"))[1]
    assert a == b


def test_sweep_over_payload(tmp_path):
    path = EXAMPLES / "arm-payload.yaml"
    base = api.load_model(path).scenario
    own = base.to_dict()["plant_payload"]
    payloads = np.unique(np.r_[0.0, 0.5, 1.0, 2.0, 3.0, own])
    r = api.sweep(path, {"plant_payload": payloads}, progress=False)
    assert r.meta["method"] == "system"
    # the planner's model has no payload: the same budget in every row
    assert np.all(r["budget_sent_J"] == r["budget_sent_J"][0])
    # a heavier hand takes more than the plan budgets while it lags behind the plan: the
    # tank's lowest point in the window falls monotonically, below 0 for any payload. (The
    # tank at the window's end and the energy exchanged are not monotonic: the unmodelled
    # weight also does work on the arm, with a sign that depends on where the move goes.)
    assert np.all(np.diff(r["e_tank_min_window_J"]) < 0), r["e_tank_min_window_J"]
    assert np.all(r["e_tank_min_window_J"][payloads > 0] < 0), r["e_tank_min_window_J"]
    # the row of the file's own payload is `easc-arm run` of the file
    i = int(np.flatnonzero(payloads == own)[0])
    figures, _ = ran(tmp_path, "arm-payload.yaml")
    assert_figures_equal({k: r[k][i] for k in figures}, figures, f"payload {own}")


def test_sweep_over_friction_and_a_grid(tmp_path):
    path = EXAMPLES / "arm-ideal.yaml"
    base = api.load_model(path).scenario
    assert base.to_dict()["plant_payload"] == 0.0
    # joint friction (Coulomb, per joint, broadcast): what the arm dissipates grows with it,
    # so the tank at the end of the window falls; 0 is the ideal file itself (tank ≈ 0)
    friction = np.array([0.0, 0.5, 1.0, 2.0])
    r = api.sweep(path, {"plant_friction": friction}, progress=False)
    assert np.all(np.diff(r["e_tank_end_window_J"]) < 0), r["e_tank_end_window_J"]
    figures, _ = ran(tmp_path, "arm-ideal.yaml")
    assert_figures_equal({k: r[k][0] for k in figures}, figures, "friction 0")
    # both at once: every combination, each row the single-parameter sweep's where it overlaps
    g = api.sweep(path, {"plant_payload": [0.0, 2.0], "plant_friction": [0.0, 1.0]}, grid=True,
                  progress=False)
    assert len(g["plant_payload"]) == 4
    for k in range(4):
        one = api.simulate(base.replace(plant_payload=g["plant_payload"][k],
                                        plant_friction=g["plant_friction"][k]))[1]
        assert_figures_equal({f: g[f][k] for f in figures}, {f: one[f] for f in figures},
                             f"grid row {k}")
    # payload and friction together take the tank lower than either alone
    low = g["e_tank_min_window_J"]
    assert low[3] < min(low[1], low[2]) and max(low[1], low[2]) < low[0], low


def test_sweep_refuses_a_key_the_arm_has_not():
    # a point mass's parameter on an arm: refused naming it, nothing run
    with pytest.raises(ValueError, match="plant_mass"):
        api.sweep(EXAMPLES / "arm-ideal.yaml", {"plant_mass": [1.0, 2.0]}, progress=False)
