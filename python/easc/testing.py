"""Helpers to run easc components without a real-time loop or a network, for tests.

* :func:`closed_loop` -- drive a :class:`easc.Controller` with a plant written in Python (or a
  :class:`easc.MassDamper`) tick by tick and record the same columns (and summary) as
  :func:`easc.simulate`;
* :func:`drive_sampler`, :func:`run_tank` -- feed arrays through one component;
* :func:`tank_balance_error` -- how far a run's tank is from ``initial + Σ budget − Σ exchanged``;
* :func:`write_run` -- write a run folder (``timeseries.csv``, ``summary.json``) in the format
  of ``easc run``, e.g. to test plotting without the command line.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Protocol, Tuple, Union, overload

import numpy as np

from ._easc import Controller, EnergySampler, EnergyTank, MassDamper, ScenarioConfig


class Plant(Protocol):
    """A plant for :func:`closed_loop`: holds a force for one period, reports its position.

    A plant that also has a ``velocity`` attribute [m/s] reports it to the controller each tick
    (recorded as ``v``, and the summary's final kinetic energy); otherwise the controller uses
    the backward difference of the positions.
    """

    def step(self, force: Any) -> Any:  # pragma: no cover - protocol
        """Advance one period with ``force`` held; return the new position."""
        ...


def plant_of(config: ScenarioConfig) -> MassDamper:
    """The simulated physical system of ``config`` as a :class:`easc.MassDamper`."""
    d = config.to_dict()
    return MassDamper(
        d["plant_mass"],
        d["plant_damping"],
        d["rates_loop"],
        position=d["plant_position"],
        velocity=d["plant_velocity"],
        integrator=d["plant_integrator"],
        dof=d["dof"],
    )


_COLUMNS = ("t", "sp", "x", "x_model", "v", "F", "dH_budget", "dH_ex", "E_tank", "E_kin",
            "E_pot", "rate", "in_window")


@overload
def closed_loop(config: ScenarioConfig, plant: Optional[Plant] = ..., ticks: Optional[int] = ...,
                divider: int = ..., *, summary: Literal[False] = ...) -> Dict[str, np.ndarray]: ...
@overload
def closed_loop(config: ScenarioConfig, plant: Optional[Plant] = ..., ticks: Optional[int] = ...,
                divider: int = ..., *, summary: Literal[True]
                ) -> Tuple[Dict[str, np.ndarray], Dict[str, Any]]: ...
def closed_loop(
    config: ScenarioConfig,
    plant: Optional[Plant] = None,
    ticks: Optional[int] = None,
    divider: int = 1,
    *,
    summary: bool = False,
) -> Union[Dict[str, np.ndarray], Tuple[Dict[str, np.ndarray], Dict[str, Any]]]:
    """Close the loop in Python: ``Controller(config, divider)`` against ``plant``, tick by tick.

    Per tick ``k``: measure ``x(k)`` (and ``v(k)`` if the plant has a ``velocity``),
    ``F(k) = controller.step(x(k), v(k))``, then the plant holds ``F(k)`` for one period -- the
    order :class:`easc.System` uses, so with the default plant (``config``'s own mass-damper)
    the columns and the summary equal :func:`easc.simulate` ``(config, divider)`` (for a
    scenario without a plant environment).

    Parameters
    ----------
    config : ScenarioConfig
    plant : object with ``step(force) -> position``, optional
        Default: :func:`plant_of` ``(config)``. Its initial position is taken from
        ``config.to_dict()["plant_position"]``.
    ticks : int, optional
        Default: ``config.ticks``.
    divider : int, default 1
        Loop ticks per sequence tick (``Model.divider``).
    summary : bool, default False
        Also return the controller's summary (computed by the core, as ``simulate``'s).

    Returns
    -------
    dict of str to numpy.ndarray, or (dict, dict) with ``summary=True``
        The columns of :func:`easc.simulate`.

    Examples
    --------
    >>> import numpy as np, easc
    >>> from easc.testing import closed_loop
    >>> cfg = easc.ScenarioConfig.paper("friction")
    >>> py, s = closed_loop(cfg, summary=True)
    >>> rust, rs = easc.simulate(cfg)
    >>> bool(np.array_equal(py["E_tank"], rust["E_tank"])), s == rs
    (True, True)
    """
    ctl = Controller(config, divider)
    p = plant if plant is not None else plant_of(config)
    n = config.ticks if ticks is None else int(ticks)
    x: Any = config.to_dict()["plant_position"]
    rec: Dict[str, List[Any]] = {k: [] for k in _COLUMNS}
    for _ in range(n):
        f = ctl.step(x, getattr(p, "velocity", None))
        rec["t"].append(ctl.t)
        rec["sp"].append(ctl.sp)
        rec["x"].append(ctl.x)
        rec["x_model"].append(ctl.x_model)
        rec["v"].append(ctl.v)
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
    if summary:
        return out, ctl.summary(getattr(p, "velocity", None))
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


_REFERENCE_KEYS = (
    "plant_mass", "plant_damping", "robot_model_mass", "robot_model_damping", "control_law_kp",
    "control_law_ki", "control_law_kd", "control_law_force_limit", "lc_model_kp", "lc_model_ki",
    "lc_model_kd", "lc_model_force_limit", "kinetic_mass", "energy_tank_initial",
)


def _zoh(m: np.ndarray, b: np.ndarray, T: float) -> "tuple[np.ndarray, np.ndarray, np.ndarray]":
    """decay, phi1, phi2 of m v' = F - b v under a held force (b = 0: T and T^2/2)."""
    a = b / m
    with np.errstate(divide="ignore", invalid="ignore"):
        phi1 = np.where(a > 0, -np.expm1(-a * T) / np.where(a > 0, a, 1.0), T)
        phi2 = np.where(a > 0, (T - phi1) / np.where(a > 0, a, 1.0), 0.5 * T * T)
    return np.exp(-a * T), phi1, phi2


def lockstep_reference(
    base: ScenarioConfig, trace: bool = False, **arrays: Any
) -> Dict[str, np.ndarray]:
    """An independent NumPy implementation of the 1-DOF use case, vectorised over scenarios.

    Written from the paper's equations and the conventions documented in ``easc-core``, not
    from its code: per tick ``k`` the setpoint ``sp(kT)`` of the plan; the estimator's PID model
    and robot model in lockstep give ``dH_budget(k) = F_m(k-1) (x_m(k) - x_m(k-1))`` (zero after
    the budget window); the loop controller's ``dH_ex(k) = F(k-1) (x(k) - x(k-1))``,
    ``E_tank += dH_budget - dH_ex``, ``F(k) = PID(sp(k), x(k))``; both masses advance by the
    exact zero-order-hold solution of ``m v' = F - b v``. The tank is a float sum. Supports
    the scenarios the batch kernel supports (1 DOF, one segment, lockstep budget, no
    adaptation, no environment, exact ZOH). Used by the tests as a reference and by
    ``bench/py_bench.py`` as the NumPy baseline.

    Parameters
    ----------
    base : ScenarioConfig
    trace : bool, default False
        Also return the per-tick columns ``sp, x, x_model, F, dH_budget, dH_ex, E_tank`` with
        shape ``(ticks, scenarios)``.
    **arrays : array-like
        Per-scenario values of numeric parameters (same names as :func:`easc.sweep`), all of
        one length; the others come from ``base``.

    Returns
    -------
    dict of str to numpy.ndarray
        ``budget_sent_J, energy_exchanged_J, e_tank_min_window_J, e_tank_max_window_J,
        e_tank_end_window_J, e_tank_final_J, final_position_error_m`` per scenario.

    Examples
    --------
    >>> import numpy as np, easc
    >>> from easc.testing import lockstep_reference
    >>> cfg = easc.ScenarioConfig.paper("friction")
    >>> ref = lockstep_reference(cfg, plant_damping=[3.0])
    >>> _, s = easc.simulate(cfg)
    >>> bool(abs(ref["e_tank_min_window_J"][0] - s["e_tank_min_window_J"]) < 1e-9)
    True
    """
    d = base.to_dict()
    if d["dof"] != 1 or d["budget"] != "lockstep" or d["adaptation"] != "none" \
            or d["rates_sequence"] != d["rates_loop"] \
            or len(d["waypoints"]) != 1 or d["environment"] is not None \
            or d["environment_model"] is not None or d["plant_integrator"] != "exact_zoh" \
            or d["robot_model_integrator"] != "exact_zoh":
        raise ValueError("lockstep_reference supports 1 DOF, one segment, lockstep budget, "
                         "no adaptation, no environment, exact ZOH, one rate")
    for k in arrays:
        if k not in _REFERENCE_KEYS:
            raise TypeError(f"unexpected parameter `{k}`; valid: {', '.join(_REFERENCE_KEYS)}")
    lens = {len(np.atleast_1d(v)) for v in arrays.values()} or {1}
    if len(lens) != 1:
        raise ValueError("all parameter arrays must have the same length")
    n = lens.pop()
    p = {k: np.broadcast_to(np.asarray(arrays.get(k, d[k]), dtype=float), (n,)).copy()
         for k in _REFERENCE_KEYS}
    T = float(d["rates_loop"])
    ticks = int(round(d["duration"] / T)) + 1
    start = float(d["start"])
    goal, dur = float(d["waypoints"][0][0]), float(d["waypoints"][0][1])
    minimum_jerk = d["profile"] == "minimum_jerk"
    end_phase = max(np.ceil(dur / T - 1e-9), 0.0)

    pd, pp1, pp2 = _zoh(p["plant_mass"], p["plant_damping"], T)
    md, mp1, mp2 = _zoh(p["robot_model_mass"], p["robot_model_damping"], T)
    x = np.full(n, float(d["plant_position"]))
    v = np.full(n, float(d["plant_velocity"]))
    xm = np.full(n, float(d["robot_model_position"]))
    vm = np.full(n, float(d["robot_model_velocity"]))
    held = np.zeros(n)
    held_m = np.zeros(n)
    prev_x, prev_xm = x.copy(), xm.copy()
    integ, integ_m = np.zeros(n), np.zeros(n)
    perr, perr_m = np.zeros(n), np.zeros(n)
    tank = p["energy_tank_initial"].copy()
    sent, spent = np.zeros(n), np.zeros(n)
    emin, emax = np.full(n, np.inf), np.full(n, -np.inf)
    eend = np.zeros(n)
    cols: Dict[str, List[np.ndarray]] = {k: [] for k in
                                         ("sp", "x", "x_model", "F", "dH_budget", "dH_ex", "E_tank")}

    def pid(sp: float, y: np.ndarray, integral: np.ndarray, prev_e: np.ndarray, first: bool,
            kp: np.ndarray, ki: np.ndarray, kd: np.ndarray, lim: np.ndarray) -> np.ndarray:
        e = sp - y
        deriv = np.zeros(n) if first else (e - prev_e) / T
        new_i = integral + T * e
        u = kp * e + ki * new_i + kd * deriv
        f = np.clip(u, -lim, lim)
        free = np.abs(u) <= lim
        integral[free] = new_i[free]
        prev_e[:] = e
        return f

    for tick in range(ticks):
        u = min(max(tick * T / dur, 0.0), 1.0)
        s = u if not minimum_jerk else u**3 * (10 - 15 * u + 6 * u * u)
        sp = start + (goal - start) * s
        in_window = (tick - 1) < end_phase
        # estimator (lockstep)
        dh_b = held_m * (xm - prev_xm) if in_window else np.zeros(n)
        prev_xm = xm.copy()
        fm = pid(sp, xm, integ_m, perr_m, tick == 0, p["lc_model_kp"], p["lc_model_ki"],
                 p["lc_model_kd"], p["lc_model_force_limit"])
        xm_rec = xm.copy()
        am = fm / p["robot_model_mass"]
        xm, vm = xm + mp1 * vm + mp2 * am, md * vm + mp1 * am
        held_m = fm
        # loop controller
        dh_ex = held * (x - prev_x)
        prev_x = x.copy()
        tank = tank + dh_b - dh_ex
        sent += dh_b
        spent += dh_ex
        f = pid(sp, x, integ, perr, tick == 0, p["control_law_kp"], p["control_law_ki"],
                p["control_law_kd"], p["control_law_force_limit"])
        if in_window:
            emin = np.minimum(emin, tank)
            emax = np.maximum(emax, tank)
            eend = tank.copy()
        if trace:
            for key, val in (("sp", np.full(n, sp)), ("x", x), ("x_model", xm_rec), ("F", f),
                             ("dH_budget", dh_b), ("dH_ex", dh_ex), ("E_tank", tank)):
                cols[key].append(np.array(val, dtype=float))
        a = f / p["plant_mass"]
        x, v = x + pp1 * v + pp2 * a, pd * v + pp1 * a
        held = f
    out: Dict[str, np.ndarray] = {
        "budget_sent_J": sent, "energy_exchanged_J": spent, "e_tank_min_window_J": emin,
        "e_tank_max_window_J": emax, "e_tank_end_window_J": eend, "e_tank_final_J": tank,
        "final_position_error_m": np.abs(prev_x - goal),
    }
    if trace:
        out.update({k: np.stack(v) for k, v in cols.items()})
    return out
