"""Helpers to run easc components without a real-time loop or a network, for tests.

* :func:`closed_loop` -- drive a :class:`easc.Controller` with a plant written in Python (or a
  :class:`easc.MassDamper`) tick by tick and record the same columns as :func:`easc.simulate`;
* :func:`drive_sampler`, :func:`run_tank` -- feed arrays through one component;
* :func:`tank_balance_error` -- how far a run's tank is from ``initial + Σ budget − Σ exchanged``;
* :func:`write_run` -- write a run folder (``timeseries.csv``, ``summary.json``) in the format
  of ``easc run``, e.g. to test plotting without the command line.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Protocol, Union

import numpy as np

from ._easc import Controller, EnergySampler, EnergyTank, MassDamper, ScenarioConfig


class Plant(Protocol):
    """A plant for :func:`closed_loop`: holds a force for one period, reports its position."""

    def step(self, force: Any) -> Any:  # pragma: no cover - protocol
        """Advance one period with ``force`` held; return the new position."""
        ...


def plant_of(config: ScenarioConfig) -> MassDamper:
    """The simulated physical system of ``config`` as a :class:`easc.MassDamper`."""
    d = config.to_dict()
    return MassDamper(
        d["plant_mass"],
        d["plant_damping"],
        d["period"],
        position=d["plant_position"],
        velocity=d["plant_velocity"],
        integrator=d["plant_integrator"],
        dof=d["dof"],
    )


def closed_loop(
    config: ScenarioConfig,
    plant: Optional[Plant] = None,
    ticks: Optional[int] = None,
) -> Dict[str, np.ndarray]:
    """Close the loop in Python: ``Controller(config)`` against ``plant``, tick by tick.

    Per tick ``k``: measure ``x(k)`` (the plant's position), ``F(k) = controller.step(x(k))``,
    then the plant holds ``F(k)`` for one period -- the order :class:`easc.System` uses, so with
    the default plant (``config``'s own mass-damper) the result equals :func:`easc.simulate`
    (for a scenario without a plant environment).

    Parameters
    ----------
    config : ScenarioConfig
    plant : object with ``step(force) -> position``, optional
        Default: :func:`plant_of` ``(config)``. Its initial position is taken from
        ``config.to_dict()["plant_position"]``.
    ticks : int, optional
        Default: ``config.ticks``.

    Returns
    -------
    dict of str to numpy.ndarray
        ``t, sp, x, x_model, F, dH_budget, dH_ex, E_tank, E_kin, E_pot, rate, in_window``.

    Examples
    --------
    >>> import numpy as np, easc
    >>> from easc.testing import closed_loop
    >>> cfg = easc.ScenarioConfig.paper("friction")
    >>> py = closed_loop(cfg)
    >>> rust, _ = easc.simulate(cfg)
    >>> bool(np.array_equal(py["E_tank"], rust["E_tank"]))
    True
    """
    ctl = Controller(config)
    p = plant if plant is not None else plant_of(config)
    n = config.ticks if ticks is None else int(ticks)
    x: Any = config.to_dict()["plant_position"]
    names = ("t", "sp", "x", "x_model", "F", "dH_budget", "dH_ex", "E_tank", "E_kin", "E_pot",
             "rate", "in_window")
    rec: Dict[str, List[Any]] = {k: [] for k in names}
    for _ in range(n):
        f = ctl.step(x)
        rec["t"].append(ctl.t)
        rec["sp"].append(ctl.sp)
        rec["x"].append(x)
        rec["x_model"].append(ctl.x_model)
        rec["F"].append(f)
        rec["dH_budget"].append(ctl.dH_budget)
        rec["dH_ex"].append(ctl.dH_ex)
        rec["E_tank"].append(ctl.E_tank)
        rec["E_kin"].append(ctl.E_kin)
        rec["E_pot"].append(ctl.E_pot)
        rec["rate"].append(ctl.rate)
        rec["in_window"].append(ctl.in_window)
        x = p.step(f)
    out = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    out["in_window"] = out["in_window"].astype(bool)
    return out


def drive_sampler(
    steering: Any,
    feedback: Any,
    initial_feedback: Any = 0.0,
    causality: Literal["force_position", "velocity_momentum"] = "force_position",
) -> np.ndarray:
    """``dH(k)`` of an :class:`easc.EnergySampler` fed ``steering[k]`` and ``feedback[k]``.

    Examples
    --------
    >>> from easc.testing import drive_sampler
    >>> drive_sampler([1.0, 2.0], [0.5, 1.0]).tolist()   # 1 N over 0.5 m, 2 N over 0.5 m
    [0.5, 1.0]
    """
    st = np.asarray(steering, dtype=float)
    fb = np.asarray(feedback, dtype=float)
    if st.shape != fb.shape:
        raise ValueError(f"steering and feedback shapes differ: {st.shape} vs {fb.shape}")
    s = EnergySampler(initial_feedback, causality)
    if st.ndim == 1:
        return np.array([s.sample(float(a), float(b)) for a, b in zip(st, fb)])
    return np.array([s.sample(list(a), list(b)) for a, b in zip(st, fb)])


def run_tank(budgets: Any, exchanged: Any, initial: float = 0.0) -> np.ndarray:
    """Levels of an :class:`easc.EnergyTank` after each ``update(budgets[k], exchanged[k])``.

    Examples
    --------
    >>> from easc.testing import run_tank
    >>> run_tank([1.0, 0.5], [0.25, 0.25], initial=1.0).tolist()
    [1.75, 2.0]
    """
    t = EnergyTank(initial)
    return np.array([t.update(float(b), float(e)) for b, e in zip(budgets, exchanged)])


def tank_balance_error(columns: Mapping[str, Any], tank_initial: float = 0.0) -> float:
    """``max |E_tank(k) − (initial + Σ_{j≤k} dH_budget(j) − Σ_{j≤k} dH_ex(j))|`` of a run [J].

    The reference sums are exact (``fractions.Fraction``), so the result measures the tank,
    not the reference.

    Examples
    --------
    >>> import easc
    >>> from easc.testing import tank_balance_error
    >>> cols, _ = easc.simulate(easc.ScenarioConfig.paper("friction"))
    >>> tank_balance_error(cols) < 1e-12
    True
    """
    from fractions import Fraction

    b = np.asarray(columns["dH_budget"], dtype=float)
    e = np.asarray(columns["dH_ex"], dtype=float)
    lvl = np.asarray(columns["E_tank"], dtype=float)
    worst = 0.0
    acc = Fraction(float(tank_initial))
    for k in range(len(lvl)):
        acc += Fraction(float(b[k])) - Fraction(float(e[k]))
        worst = max(worst, abs(float(Fraction(float(lvl[k])) - acc)))
    return worst


_VECTOR = ("sp", "x", "x_model", "v", "F")
_ORDER = ("t", "sp", "x", "x_model", "v", "F", "dH_budget", "dH_ex", "E_tank", "E_kin",
          "E_pot", "rate", "in_window")


def write_run(
    run_dir: Union[str, "os.PathLike[str]"],
    columns: Mapping[str, Any],
    summary: Optional[Mapping[str, Any]] = None,
    scenario: str = "python",
) -> str:
    """Write ``timeseries.csv`` and ``summary.json`` like ``easc run`` does; returns the folder.

    Vector columns of shape ``(ticks, N)`` become ``sp_0 … sp_{N-1}``; ``in_window`` is 0/1.
    """
    os.makedirs(run_dir, exist_ok=True)
    header = []
    data = []
    for name in _ORDER:
        if name not in columns:
            continue
        a = np.asarray(columns[name])
        if name in _VECTOR and a.ndim == 2:
            for i in range(a.shape[1]):
                header.append(f"{name}_{i}")
                data.append(a[:, i].astype(float))
        else:
            header.append(name)
            data.append(a.astype(float))
    table = np.column_stack(data)
    fmt = ["%.17g"] * len(header)
    if "in_window" in header:
        fmt[header.index("in_window")] = "%d"
    np.savetxt(os.path.join(run_dir, "timeseries.csv"), table, delimiter=",",
               header=",".join(header), comments="", fmt=fmt)
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump({"scenario": scenario, "figures": dict(summary or {})}, f, indent=2)
    return os.fspath(run_dir)
