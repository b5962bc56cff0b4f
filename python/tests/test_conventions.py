"""The package follows the scientific-Python conventions a researcher expects: it leaves
matplotlib's backend alone and draws into axes it is given, results convert to pandas and
polars, sweeps keep per-scenario arrays apart from metadata and run on any
``concurrent.futures`` executor (a local Dask cluster included), and a missing file is a
``FileNotFoundError``."""

import csv
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import easc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_plot_keeps_the_users_backend():
    # a fresh interpreter on a non-Agg file backend: drawing and saving must not switch it
    code = (
        "import matplotlib; matplotlib.use('svg');"
        "import easc, easc.plot as p, os, tempfile;"
        "out = os.path.join(tempfile.mkdtemp(), 'f.png');"
        "p.paper_figure(easc.simulate(easc.ScenarioConfig.paper('ideal')), out);"
        "p.sweep_figure(easc.sweep(easc.ScenarioConfig.paper('friction'),"
        " {'plant_damping': [1.0, 2.0]}, progress=False), 'plant_damping');"
        "print(matplotlib.get_backend(), os.path.getsize(out) > 10000)"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["svg", "True"]


def test_figures_draw_into_given_axes_and_leave_the_figure_open():
    import matplotlib.pyplot as plt

    from easc.plot import paper_figure, sweep_figure

    run = easc.simulate(easc.ScenarioConfig.paper("friction"))
    fig = plt.figure()
    axes = fig.subplots(2, 2)
    assert paper_figure(run, ax=axes[0]) is fig
    r = easc.sweep(easc.ScenarioConfig.paper("friction"), {"plant_damping": [1.0, 2.0, 3.0]},
                   progress=False)
    assert sweep_figure(r, "plant_damping", ax=axes[1]) is fig
    # the plotted data are the run's own columns
    left = axes[0][0].get_lines()
    np.testing.assert_array_equal(left[2].get_ydata(), run.columns["x"])
    np.testing.assert_array_equal(axes[0][1].get_lines()[0].get_ydata(), run.columns["E_tank"])
    np.testing.assert_array_equal(np.sort(axes[1][0].get_lines()[0].get_xdata()), [1.0, 2.0, 3.0])
    assert plt.fignum_exists(fig.number)
    with pytest.raises(TypeError, match="pair of matplotlib Axes"):
        paper_figure(run, ax=axes[0][0])
    plt.close(fig)


def _cfg7():
    goal = [0.1 * (i + 1) for i in range(7)]
    return easc.ScenarioConfig(start=[0.0] * 7, waypoints=[(goal, 1.0)], duration=1.5)


def test_simulate_converts_to_pandas_and_polars_for_n_dof():
    run = easc.simulate(_cfg7())
    cols, summary = run  # still the (columns, summary) pair
    assert run.dof == 7 and summary is run.summary
    n = len(cols["t"])
    df = run.to_pandas()
    assert df.shape == (7 * n, 2 + len(cols))
    for dof in (0, 3, 6):
        part = df[df["dof"] == dof]
        np.testing.assert_array_equal(part["x"].to_numpy(), cols["x"][:, dof])
        np.testing.assert_array_equal(part["E_tank"].to_numpy(), cols["E_tank"])
        np.testing.assert_array_equal(part["tick"].to_numpy(), np.arange(n))
    pl = run.to_polars()
    assert pl.shape == df.shape and pl.columns == list(df.columns)
    np.testing.assert_array_equal(pl["sp"].to_numpy(), df["sp"].to_numpy())
    wide = run.to_pandas(long=False)
    assert wide.shape == (n, len(cols) + 5 * 6)
    np.testing.assert_array_equal(wide["F_6"].to_numpy(), cols["F"][:, 6])


def test_wide_frame_matches_the_cli_csv(tmp_path):
    # the same model through `easc run` (the Rust CSV writer): same header, same numbers
    from easc.cli import main

    model = os.path.join(ROOT, "examples", "point-mass-7dof.yaml")
    assert main(["run", model, "--out", str(tmp_path / "o")]) == 0
    with open(tmp_path / "o" / "timeseries.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    wide = easc.simulate(easc.load_model(model).scenario).to_pandas(long=False)
    assert list(wide.columns) == header
    for j, name in enumerate(header):
        np.testing.assert_allclose(wide[name].to_numpy(dtype=float), data[:, j], rtol=1e-12,
                                   atol=1e-12, err_msg=name)


def test_sweep_keeps_metadata_apart():
    b = np.linspace(0.5, 5.0, 9)
    r = easc.sweep(easc.ScenarioConfig.paper("friction"), {"plant_damping": b}, progress=False)
    assert isinstance(r, easc.SweepResult) and r.scenarios == 9 and r.params == ["plant_damping"]
    for k in r:
        assert np.asarray(r[k]).shape[0] == 9, k
    for k in ("method", "ticks_total", "elapsed_s", "threads", "chunks", "scenario_ticks_per_s"):
        assert k in r.meta and k not in r
    with pytest.raises(KeyError, match=r"\.meta"):
        r["method"]
    df = r.to_pandas()
    assert df.shape == (9, len(r)) and list(df.columns) == list(r)


def _reference(base, params):
    return easc.sweep(base, params, progress=False, threads=1)


def test_sweep_on_a_process_pool_equals_the_local_sweep():
    base = easc.ScenarioConfig.paper("friction")
    params = {"plant_damping": np.linspace(0.5, 5.0, 11), "control_law_kp": np.linspace(200, 600, 11)}
    ref = _reference(base, params)
    seen = []
    with ProcessPoolExecutor(2) as ex:
        r = easc.sweep(base, params, executor=ex, chunks=4,
                       progress=lambda done, total: seen.append((done, total)))
    assert r.meta["chunks"] == 4 and seen[-1] == (11, 11) and len(seen) == 4
    assert r.meta["ticks_total"] == ref.meta["ticks_total"]
    assert list(r) == list(ref)
    for k in ref:
        np.testing.assert_array_equal(r[k], ref[k], err_msg=k)


def test_sweep_on_a_local_dask_cluster():
    distributed = pytest.importorskip("distributed")
    base = easc.ScenarioConfig.paper("adapted")  # the full System per scenario
    params = {"plant_damping": np.linspace(1.0, 4.0, 6)}
    ref = _reference(base, params)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        r = easc.sweep(base, params, executor=client.get_executor(), chunks=3, progress=False)
    assert r.meta["method"] == "system" == ref.meta["method"]
    for k in ref:
        np.testing.assert_array_equal(r[k], ref[k], err_msg=k)


def test_sweep_executor_errors_are_clear():
    base = easc.ScenarioConfig.paper("friction")
    with pytest.raises(TypeError, match="submit"):
        easc.sweep(base, {"plant_damping": [1.0]}, executor=object(), progress=False)
    with ProcessPoolExecutor(1) as ex:
        with pytest.raises(ValueError, match="chunks"):
            easc.sweep(base, {"plant_damping": [1.0]}, executor=ex, chunks=0, progress=False)
        # a bad value raised in the worker reaches the caller as the same error
        with pytest.raises(ValueError, match="plant.damping"):
            easc.sweep(base, {"plant_damping": [1.0, -1.0]}, executor=ex, progress=False)


def test_missing_files_raise_os_errors(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        easc.load_model(tmp_path / "nope.yaml")
    assert "nope.yaml" in str(e.value)
    with pytest.raises(IsADirectoryError):
        easc.load_model(tmp_path)
    from easc.plot import read_run

    with pytest.raises(FileNotFoundError):
        read_run(tmp_path / "no-run")
