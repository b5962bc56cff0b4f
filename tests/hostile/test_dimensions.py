"""Dimensions: a 7-DOF model runs in every host (`easc run`, `--realtime`, `launch`, Python)
with each vector signal in 7 columns and an energy balance that closes; 12 DOF runs; 13 DOF,
or any larger number, is refused at `dimension:` with the supported range (exit 1, nothing
written)."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys

import pytest

from conftest import EXAMPLES, assert_clean, run

SEVEN = EXAMPLES / "point-mass-7dof.yaml"
VECTORS = ("sp", "x", "x_model", "v", "F")
# the example's plant, per axis (also asserted against summary.json below)
MASS = [1.0, 1.5, 2.0, 2.5, 3.0, 0.5, 0.8]
DAMPING = [1.0, 2.0, 0.5, 3.0, 1.5, 0.2, 1.0]


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    cols = {h: [float(r[i]) for r in rows[1:]] for i, h in enumerate(head)}
    return head, cols


def widened(n: int) -> str:
    """The 7-DOF example with `n` axes, axis j a copy of axis j % 7."""
    text = SEVEN.read_text().replace("dimension: 7", f"dimension: {n}")

    def widen(m):
        items = [s.strip() for s in m.group(1).split(",")]
        if len(items) != 7:
            return m.group(0)
        return "[" + ", ".join(items[j % 7] for j in range(n)) + "]"

    return re.sub(r"\[([^\[\]]*)\]", widen, text)


def dissipated(m: float, b: float, v0: float, f: float, t: float) -> float:
    """Energy b ∫ v² dt lost to viscous friction over one period `t` of a mass `m` with
    damping `b` > 0, starting at velocity `v0` under a constant force `f`: the closed-form
    solution v(s) = a + c e^(-λ s), a = f/b, c = v0 - a, λ = b/m."""
    lam = b / m
    a = f / b
    c = v0 - a
    e1 = -math.expm1(-lam * t)
    e2 = -math.expm1(-2 * lam * t)
    return b * (a * a * t + 2 * a * c * e1 / lam + c * c * e2 / (2 * lam))


def check_energy_balance(cols, n: int, period: float) -> float:
    """Σ dH_ex over the run (what the energy observer sampled) = the plant's kinetic energy
    change + its friction losses, both from the physics of the recorded velocities and held
    forces. Returns Σ dH_ex."""
    ticks = len(cols["t"])
    ex = sum(cols["dH_ex"][1:])
    ke = lambda k: sum(0.5 * MASS[j % 7] * cols[f"v_{j}"][k] ** 2 for j in range(n))
    loss = 0.0
    for j in range(n):
        v, f = cols[f"v_{j}"], cols[f"F_{j}"]
        loss += sum(dissipated(MASS[j % 7], DAMPING[j % 7], v[k], f[k], period) for k in range(ticks - 1))
    d_ke = ke(ticks - 1) - ke(0)
    assert ex > 1.0  # the run did work
    assert abs(ex - (d_ke + loss)) <= 1e-10 * ex, (ex, d_ke, loss)
    # the tank ledger: E_tank = E_tank(0) + Σ dH_budget - Σ dH_ex
    budget = sum(cols["dH_budget"][1:])
    assert abs(cols["E_tank"][-1] - (cols["E_tank"][0] + budget - ex)) <= 1e-9
    return ex


def test_seven_dof_check_and_run_give_seven_columns_and_a_closed_energy_balance(easc_bin, tmp_path):
    p = run(["check", SEVEN])
    assert_clean(p, (0,))
    assert "dimension 7" in p.stdout
    out = tmp_path / "o7"
    assert_clean(run(["run", SEVEN, "-o", out]), (0,))
    head, cols = read_csv(out / "timeseries.csv")
    for v in VECTORS:
        assert [h for h in head if h.startswith(v + "_") and h[len(v) + 1:].isdigit()] == [
            f"{v}_{j}" for j in range(7)
        ], head
    assert len(head) == 1 + 5 * 7 + 7
    assert len(cols["t"]) == 3001
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dimension"] == 7
    ex = check_energy_balance(cols, 7, 1e-3)
    assert abs(summary["figures"]["energy_exchanged_J"] - ex) <= 1e-9
    # the plan's goal per axis is reached
    goal = [1.0, -0.5, 0.3, 0.8, -0.2, 0.6, 0.1]
    assert max(abs(cols[f"x_{j}"][-1] - goal[j]) for j in range(7)) < 1e-3


def test_twelve_dof_runs_and_its_energy_balance_closes(easc_bin, tmp_path):
    model = tmp_path / "d12.yaml"
    model.write_text(widened(12))
    out = tmp_path / "o12"
    assert_clean(run(["run", model, "-o", out, "--duration", "1.5"]), (0,))
    head, cols = read_csv(out / "timeseries.csv")
    assert [h for h in head if h.startswith("F_")] == [f"F_{j}" for j in range(12)]
    check_energy_balance(cols, 12, 1e-3)
    # axis 7 + j is a copy of axis j: the same trajectory, bit for bit
    for j in range(5):
        assert cols[f"x_{7 + j}"] == cols[f"x_{j}"]


@pytest.mark.parametrize("n", [13, 64, 1_000_000_000_000_000])
@pytest.mark.parametrize("cmd", ["check", "run", "launch"])
def test_an_unsupported_dimension_is_refused_at_its_location(easc_bin, tmp_path, n, cmd):
    text = widened(13) if n == 13 else SEVEN.read_text().replace("dimension: 7", f"dimension: {n}")
    model = tmp_path / "bad.yaml"
    model.write_text(text)
    line = 1 + text.splitlines().index(f"dimension: {n}")
    out = tmp_path / "out"
    args = {"check": ["check", model], "run": ["run", model, "-o", out],
            "launch": ["launch", model, "--out", out, "--quiet"]}[cmd]
    p = run(args, timeout=60)
    assert_clean(p, (1,))
    assert f"bad.yaml:{line}:12: error[E108]: `dimension` = {n} is not supported: " \
           "the supported dimensions are 1 to 12" in p.stderr, p.stderr
    assert not out.exists()


def test_seven_dof_realtime_run_records_and_replays_exactly(easc_bin, tmp_path):
    rec = tmp_path / "r7.mcap"
    out = tmp_path / "rt"
    p = run(["run", "--realtime", SEVEN, "--duration", "0.3", "--stall-limit-ms", "0",
             "--record", rec, "-o", out], timeout=60)
    assert_clean(p, (0,))
    rt = json.loads((out / "realtime.json").read_text())
    assert rt["loop"]["ticks_run"] + rt["loop"]["ticks_skipped"] == 301
    # the tank's ledger closes: final level = credited budget - exchanged energy
    assert abs(rt["e_tank_final_J"] - (rt["budget_credited_J"] - rt["energy_exchanged_J"])) <= 1e-9
    assert rt["energy_exchanged_J"] > 0.1
    # the 7-DOF recording replays bit for bit through a fresh observer
    p = run(["replay", rec], timeout=60)
    assert_clean(p, (0,))
    assert "EXACT" in p.stdout, p.stdout
    # and exports 7 columns per vector signal
    csv_out = tmp_path / "r7.csv"
    p = run(["log", "export", rec, "--csv", csv_out], timeout=60)
    assert_clean(p, (0,))
    head = csv_out.read_text().splitlines()[0].split(",")
    assert sum(1 for h in head if re.fullmatch(r"x_\d+", h)) == 7, head


def test_seven_dof_launch_equals_the_in_process_run(easc_bin, tmp_path):
    ref = tmp_path / "ref"
    assert_clean(run(["run", SEVEN, "-o", ref, "--duration", "0.5"]), (0,))
    out = tmp_path / "net"
    p = run(["launch", SEVEN, "--duration", "0.5", "--quiet", "--out", out], timeout=120)
    assert_clean(p, (0,))
    loop = json.loads((out / "loop.json").read_text())
    _, a = read_csv(ref / "timeseries.csv")
    _, b = read_csv(out / "timeseries.csv")
    assert list(a) == list(b) and len(b["t"]) == 501
    if loop["late_ticks"] == 0:
        # every setpoint in time: the two processes compute what one process does
        for k in a:
            assert max(abs(x - y) for x, y in zip(a[k], b[k])) <= 1e-12, k
    check_energy_balance(b, 7, 1e-3)


PY = r"""
import json, sys, easc
m = easc.load_model(sys.argv[1])
cols, summary = easc.simulate(m.scenario)
out = {"dof": m.scenario.dof, "x_shape": list(cols["x"].shape),
       "x_last": cols["x"][-1].tolist(), "dH_ex": float(cols["dH_ex"][1:].sum()),
       "e_tank": float(cols["E_tank"][-1])}
errors = []
for n in (0, 13):
    try:
        easc.ScenarioConfig(dof=n)
    except ValueError as e:
        errors.append(str(e))
try:
    easc.Pid([400.0] * 13, 0.0, 0.0, 1e-3)
except ValueError as e:
    errors.append(str(e))
out["errors"] = errors
c12 = easc.ScenarioConfig(dof=12, duration=0.2)
cols12, _ = easc.simulate(c12)
out["x12_shape"] = list(cols12["x"].shape)
print(json.dumps(out))
"""


def test_python_simulates_the_seven_dof_model_like_the_cli(easc_bin, tmp_path):
    pytest.importorskip("easc", reason="the easc Python package is not installed")
    p = subprocess.run([sys.executable, "-c", PY, str(SEVEN)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout)
    assert got["dof"] == 7 and got["x_shape"] == [3001, 7] and got["x12_shape"] == [201, 12]
    out = tmp_path / "o7"
    assert_clean(run(["run", SEVEN, "-o", out]), (0,))
    _, cols = read_csv(out / "timeseries.csv")
    assert max(abs(got["x_last"][j] - cols[f"x_{j}"][-1]) for j in range(7)) <= 1e-12
    assert abs(got["dH_ex"] - sum(cols["dH_ex"][1:])) <= 1e-9
    assert abs(got["e_tank"] - cols["E_tank"][-1]) <= 1e-12
    assert len(got["errors"]) == 3
    for e in got["errors"]:
        assert "`dof`" in e and "one of [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]" in e, e
