"""Figures: the paper layout from a run folder or arrays, and sweep plots."""

import json
import os

import numpy as np
import pytest

import easc
from easc.plot import paper_figure, read_csv, read_run, sweep_figure
from easc.testing import write_run

PNG = b"\x89PNG\r\n\x1a\n"


def _png(path):
    with open(path, "rb") as f:
        return f.read(8) == PNG and os.path.getsize(path) > 20_000


def test_csv_round_trip_equals_simulate(tmp_path):
    cols, summary = easc.simulate(easc.ScenarioConfig.paper("adapted"))
    d = write_run(tmp_path / "run", cols, summary, scenario="adapted")
    back, figs = read_run(d)
    assert list(back) == easc.COLUMNS
    for k in cols:
        np.testing.assert_array_equal(back[k], cols[k], err_msg=k)
    assert figs["window_end_s"] == summary["window_end_s"]
    assert figs["scenario"] == "adapted"


def test_paper_figure_from_run_folder(tmp_path):
    cols, summary = easc.simulate(easc.ScenarioConfig.paper("friction"))
    d = write_run(tmp_path / "run", cols, summary, scenario="friction")
    fig = paper_figure(d, tmp_path / "fig.png")
    assert _png(tmp_path / "fig.png")
    ax_x, ax_e = fig.axes[0], fig.axes[1]
    labels = [l.get_label() for l in ax_x.get_lines()]
    assert labels == ["setpoint sp", "robot model x_model", "robot x"]
    np.testing.assert_array_equal(ax_x.get_lines()[2].get_ydata(), cols["x"])
    np.testing.assert_array_equal(ax_e.get_lines()[0].get_ydata(), cols["E_tank"])
    # window end marked at the summary's value
    marks = [l for l in ax_e.get_lines() if l.get_label().startswith("window end")]
    assert marks and marks[0].get_xdata()[0] == summary["window_end_s"]
    assert fig._suptitle.get_text() == "friction"


def test_paper_figure_from_arrays_and_n_dof(tmp_path):
    cfg = easc.ScenarioConfig(dof=2, waypoints=[([1.0, 0.5], 1.0)])
    cols, s = easc.simulate(cfg)
    fig = paper_figure((cols, s), tmp_path / "f2.png")
    assert _png(tmp_path / "f2.png")
    assert len(fig.axes[0].get_lines()) == 6
    d = write_run(tmp_path / "r2", cols, s)
    with open(os.path.join(d, "timeseries.csv")) as f:
        assert f.readline().startswith("t,sp_0,sp_1,x_0,x_1,")
    back = read_csv(os.path.join(d, "timeseries.csv"))
    np.testing.assert_array_equal(back["x"], cols["x"])
    paper_figure(d, tmp_path / "f3.png")
    assert _png(tmp_path / "f3.png")


def test_paper_figure_reads_cli_summary_layout(tmp_path):
    cols, s = easc.simulate(easc.ScenarioConfig.paper("ideal"))
    d = write_run(tmp_path / "r", cols, s)
    # `easc run` nests the figures under "figures" next to "scenario"/"parameters"
    with open(os.path.join(d, "summary.json"), "w") as f:
        json.dump({"scenario": "ideal", "figures": s, "parameters": {}}, f)
    fig = paper_figure(d)
    assert fig._suptitle.get_text() == "ideal"


def test_paper_figure_errors(tmp_path):
    with pytest.raises(ValueError, match="no `E_tank` column"):
        paper_figure({"t": [0.0], "sp": [0.0], "x": [0.0], "x_model": [0.0], "dH_budget": [0.0]})
    with pytest.raises(TypeError):
        paper_figure(42)  # type: ignore[arg-type]
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "timeseries.csv").write_text("t,x\n0,1\n0.1\n")
    with pytest.raises(ValueError, match="line 3"):
        read_csv(bad / "timeseries.csv")


def test_sweep_figure(tmp_path):
    r = easc.sweep(easc.ScenarioConfig.paper("friction"),
                   {"plant_damping": np.linspace(0.5, 5.0, 30)}, progress=False)
    fig = sweep_figure(r, "plant_damping", tmp_path / "s.png", threshold=-0.5)
    with open(tmp_path / "s.png", "rb") as f:
        assert f.read(8) == PNG
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), r["e_tank_min_window_J"])
    with pytest.raises(ValueError, match="no `control_law_kp`"):
        sweep_figure(r, "control_law_kp")
