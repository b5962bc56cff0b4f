"""The passivity limiter's hard bound (issue 12 item 1: E_tank >= floor at loop rate, the energy
delivered never more than budget + initial tank) on the velocity/momentum port, with friction
the estimator does not model (the analogue of the paper's friction 3x case).

Found by an audit: the velocity-port bound was D(V) = m V^2 - m V V_held, which counts holding a
velocity as free while the real damping draws b V^2 T every tick; on examples/velocity-source.yaml
with the limiter on and the real damping 3x the model's the tank ended about 2 J below its
floor and the robot took twice the budget. The layer now measures the friction from the
impulse the drive gave over each interval and bounds D(V) = (m + c T) V^2 - m V V_held; both
the frictionless and the damped source keep the floor (the damped one from its second moving
interval on: over the first, the friction is not measured yet)."""

import csv
import json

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


def test_damped_velocity_source_keeps_the_floor(easc_bin, tmp_path):
    rows = run_rows(tmp_path, 3)
    b, period = 3.0, 1e-3
    # the first tick that commands a velocity: over that first interval nothing has measured
    # the friction yet, so it may take b V² T beyond the bound (docs/energy-safety.md)
    j = next(i for i, r in enumerate(rows) if float(r["F"]) != 0.0)
    first = b * float(rows[j]["F"]) ** 2 * period
    assert float(rows[j + 1]["E_tank"]) >= -first - 1e-9
    assert min(float(r["E_tank"]) for r in rows[j + 2:]) >= -1e-9
    delivered = sum(float(r["dH_ex"]) for r in rows)
    budget = sum(float(r["dH_budget"]) for r in rows)
    assert delivered <= budget + first + 1e-9
    # the limiter held the robot back: it took what the plan paid for, not the 4 J it would
    assert delivered >= 0.9 * budget
