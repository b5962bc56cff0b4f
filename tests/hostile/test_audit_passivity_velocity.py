"""The passivity limiter's hard bound (issue 12 item 1: E_tank >= floor at loop rate, the energy
delivered never more than budget + initial tank) on the velocity/momentum port, with friction
the estimator does not model (the analogue of the paper's friction 3x case).

Found by the audit, NOT fixed: the velocity-port bound D(V) = m V^2 - m V V_held assumes a
frictionless source (docs/energy-safety.md lists `T b V^2` per tick as a residual), so holding a
constant velocity counts as "draws nothing" while the real damping draws b V^2 T every tick:
on examples/velocity-source.yaml with the limiter on and the real damping 3x the model's the
tank ends about 2 J below its floor and the robot takes twice the budget, unbounded in time
(not one interval's residual). Inside the stated assumptions (frictionless source) the bound
holds; that case is checked here too."""

import csv
import json

import pytest

from conftest import EXAMPLES, run

LIMIT = """      limit:
        kind: passivity
        params: { floor: 0 J }
  cart:"""


def model(tmp_path, plant_damping):
    text = (EXAMPLES / "velocity-source.yaml").read_text()
    head, cart = text.split("  cart:", 1)
    plant = "params: { type: velocity_source, mass: 1 kg, damping: 1 N*s/m }"
    assert plant in cart
    cart = cart.replace(plant, plant.replace("damping: 1 N*s/m", f"damping: {plant_damping} N*s/m"))
    p = tmp_path / "vs.yaml"
    p.write_text((head + LIMIT + cart).replace("$schema=../schema", f"$schema={EXAMPLES.parent}/schema"))
    return p


def run_rows(tmp_path, damping):
    p = run(["run", model(tmp_path, damping), "-o", tmp_path / "out"])
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(tmp_path / "out" / "timeseries.csv")))
    fig = json.loads((tmp_path / "out" / "summary.json").read_text())["figures"]
    assert fig["passivity_floor_J"] == 0.0
    return rows


def test_frictionless_velocity_source_keeps_the_floor(easc_bin, tmp_path):
    rows = run_rows(tmp_path, 0)
    assert min(float(r["E_tank"]) for r in rows) >= 0.0
    delivered = sum(float(r["dH_ex"]) for r in rows)
    budget = sum(float(r["dH_budget"]) for r in rows)
    assert delivered <= budget + 1e-12


@pytest.mark.xfail(strict=True, reason="audit: the velocity-port bound ignores the source's damping "
                   "(docs/energy-safety.md residual T*b*V^2 per tick, which accumulates); not fixed")
def test_damped_velocity_source_keeps_the_floor(easc_bin, tmp_path):
    rows = run_rows(tmp_path, 3)
    assert min(float(r["E_tank"]) for r in rows) >= -1e-9
