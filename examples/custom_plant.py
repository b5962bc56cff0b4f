#!/usr/bin/env python3
"""A plant written in Python driven by the easc control software, tick by tick.

``easc.Controller`` is the core's sequence layer (EaSC: setpoint computing + energy estimator)
and loop layer (PID + energy observer and tank + watchdog and safe behaviour) without a plant:
each tick Python passes the measured position and velocity and gets the force to hold. Here
the "robot" is a cart with viscous friction *and* Coulomb friction (which the estimator's model
does not know), simulated in Python with small sub-steps. The tank shows the unmodelled
dissipation; the summary is the core's, as for ``easc.simulate``.

    python examples/custom_plant.py --out out/python-custom
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import easc  # noqa: E402
from easc.plot import paper_figure  # noqa: E402
from easc.testing import closed_loop  # noqa: E402


class CoulombCart:
    """m v' = F - b v - Fc sign(v), integrated with `sub` semi-implicit Euler sub-steps."""

    def __init__(self, m: float, b: float, fc: float, period: float, sub: int = 20) -> None:
        self.m, self.b, self.fc, self.h, self.sub = m, b, fc, period / sub, sub
        self.x = self.v = 0.0

    @property
    def velocity(self) -> float:
        """Measured velocity [m/s], reported to the controller each tick."""
        return self.v

    def step(self, f: float) -> float:
        for _ in range(self.sub):
            friction = self.b * self.v + self.fc * math.tanh(self.v / 1e-3)
            self.v += self.h * (f - friction) / self.m
            self.x += self.h * self.v
        return self.x


def main(argv: "list[str] | None" = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("out", "python-custom"))
    ap.add_argument("--coulomb", type=float, default=0.5, help="Coulomb friction [N]")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    cfg = easc.ScenarioConfig.paper("ideal").replace(name="coulomb")
    cols, summary = closed_loop(cfg, CoulombCart(1.0, 1.0, a.coulomb, cfg.period), summary=True)
    print(f"Coulomb friction {a.coulomb} N: min E_tank in window "
          f"{summary['e_tank_min_window_J']:+.4f} J (about -Fc * 1 m = {-a.coulomb:+.4f} J "
          f"expected), final x {cols['x'][-1]:.4f} m, "
          f"energy exchanged {summary['energy_exchanged_J']:.4f} J")
    path = os.path.join(a.out, "custom_plant.png")
    paper_figure(cols, path, title=f"Python plant with Coulomb friction {a.coulomb} N")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
