#!/usr/bin/env python3
"""A friction sweep for fault detection: 1,000 values of the real friction, run in parallel.

The estimator's model keeps 1 Ns/m while the real friction is drawn uniformly from 0.5 to
5 Ns/m (the paper's friction scenario, no adaptation). Every run's minimum tank level in the
budget window and the energy it spent are plotted against the friction, so a detection
threshold can be read off: a tank that falls below ``--threshold`` J flags friction above the
printed value.

    python examples/friction_sweep.py --out out/python-sweep
"""

from __future__ import annotations

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import easc  # noqa: E402
from easc.plot import sweep_figure  # noqa: E402


def main(argv: "list[str] | None" = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("out", "python-sweep"))
    ap.add_argument("-n", type=int, default=1000, help="number of friction values")
    ap.add_argument("--threshold", type=float, default=-0.5, help="tank alarm level [J]")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    friction = np.random.default_rng(a.seed).uniform(0.5, 5.0, a.n)
    r = easc.sweep(easc.ScenarioConfig.paper("friction"), {"plant_damping": friction})
    print(f"{a.n} scenarios x {r['ticks'][0]} ticks on {r.meta['threads']} threads "
          f"({r.meta['method']} kernel): {r.meta['elapsed_s']:.3f} s, "
          f"{r.meta['scenario_ticks_per_s']:.3g} scenario-ticks/s")
    order = np.argsort(friction)
    b, emin = friction[order], r["e_tank_min_window_J"][order]
    below = b[emin < a.threshold]
    if below.size:
        print(f"min E_tank < {a.threshold} J for real friction >= {below.min():.3f} Ns/m "
              f"(model: 1 Ns/m)")
    else:
        print(f"min E_tank never falls below {a.threshold} J in this range")
    path = os.path.join(a.out, "friction_sweep.png")
    sweep_figure(r, "plant_damping", path, xlabel="real friction b [N s/m]",
                 threshold=a.threshold)
    arrays = {k: v for k, v in r.items() if isinstance(v, np.ndarray)}
    np.savez(os.path.join(a.out, "friction_sweep.npz"), **arrays)  # type: ignore[arg-type]
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
