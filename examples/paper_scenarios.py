#!/usr/bin/env python3
"""The paper's three scenarios (Fig. 8-10) from Python: run, print the figures of merit, draw.

Loads examples/paper-{ideal,friction,adapted}.yaml with the model language when they are next to
this script, else uses the built-in ``ScenarioConfig.paper(...)`` (the same parameters), runs
each in Rust with ``easc.simulate`` and writes ``<out>/<scenario>.png`` in the paper's layout.

    python examples/paper_scenarios.py --out out/python-paper
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Literal

import matplotlib

matplotlib.use("Agg")

import easc  # noqa: E402
from easc.plot import paper_figure  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


Which = Literal["ideal", "friction", "adapted"]


def scenario(which: Which) -> easc.ScenarioConfig:
    path = os.path.join(HERE, f"paper-{which}.yaml")
    if os.path.exists(path):
        return easc.load_model(path).scenario
    return easc.ScenarioConfig.paper(which)


def main(argv: "list[str] | None" = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("out", "python-paper"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    print(f"{'scenario':9} {'E_tank min/max in window [J]':>30} {'final [J]':>10} "
          f"{'spent [J]':>10} {'goal at [s]':>11}")
    names: tuple[Which, ...] = ("ideal", "friction", "adapted")
    for fig_no, which in enumerate(names, start=8):
        cols, s = easc.simulate(scenario(which))
        path = os.path.join(a.out, f"{which}.png")
        paper_figure((cols, s), path, title=f"{which} (paper Fig. {fig_no})")
        goal = s["goal_reached_s"]
        print(f"{which:9} {s['e_tank_min_window_J']:>+14.4f} / {s['e_tank_max_window_J']:<+14.4f}"
              f"{s['e_tank_final_J']:>+10.4f} {s['energy_exchanged_J']:>10.4f} "
              f"{'never' if goal is None else f'{goal:.3f}':>11}   -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
