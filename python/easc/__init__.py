"""easc -- energy-aware sequence control for robots, from Python.

The components of Cobos Mendez et al., *On Structuring Energy-aware Sequence-control Software*
(RoSE'22), implemented in Rust (``easc-core``) and exposed here with the same names:

* :class:`ScenarioConfig` -- a complete scenario (``ScenarioConfig.paper("ideal")``, keyword
  arguments named after the Rust fields, ``plant_damping=3.0``, or
  ``load_model("examples/paper-ideal.yaml").scenario`` from a model file);
* :func:`simulate` -- run it in Rust, get the time series as NumPy arrays and the summary;
* :class:`System` -- the closed loop stepped tick by tick from Python;
* :class:`Controller` -- the control software without a plant (the core's sequence layer and
  loop layer): a plant or driver written in Python supplies the position and gets the force;
  the two messages between the layers are :class:`Down` and :class:`Up`;
* :func:`sweep` -- parameter grids or samples run in Rust in parallel;
* components: :class:`EnergyTank`, :class:`EnergySampler`, :class:`Pid`,
  :class:`LoopController`, :class:`MassDamper`, :class:`Trajectory`, :class:`EnergyEstimator`;
* :mod:`easc.plot` -- the paper's Fig. 8-10 layout and sweep plots;
* :mod:`easc.testing` -- helpers to run components without a real-time loop or network.

Examples
--------
>>> import easc
>>> cols, summary = easc.simulate(easc.ScenarioConfig.paper("friction"))
>>> summary["fraction_negative_window"] > 0.5     # 3x friction: the tank runs dry
True
"""

from __future__ import annotations

import os
from typing import Optional, Union

from . import _easc
from ._easc import (
    COLUMNS,
    KEYS,
    SWEEP_KEYS,
    Controller,
    Down,
    EnergyEstimator,
    EnergySampler,
    EnergyTank,
    LoopController,
    MassDamper,
    Model,
    ModelError,
    Pid,
    ScenarioConfig,
    System,
    TickRecord,
    Trajectory,
    Up,
    __version__,
    load_model_str,
    plan,
)
from .results import Run, SweepResult
from .sweep import grid, sweep


def simulate(
    config: Union[ScenarioConfig, str, "os.PathLike[str]"], divider: Optional[int] = None
) -> Run:
    """Run a scenario to the end in Rust: its time series and summary as a :class:`Run`
    (a ``(columns, summary)`` tuple with ``.to_pandas()`` / ``.to_polars()``).

    ``config`` is a :class:`ScenarioConfig` or the path of a model file (loaded with
    :func:`load_model`, run at the model's rates, as ``easc run`` runs it). ``divider`` is the
    number of loop ticks per sequence tick (default: the configuration's own
    ``rates_sequence / rates_loop``). An arm model (``type: mujoco``) needs the extension built
    with easc-python's cargo feature ``mujoco``; without it the ``ValueError`` names the
    feature. Errors as :class:`System`.
    """
    if isinstance(config, (str, os.PathLike)):
        model = load_model(config)
        config = model.scenario
        divider = model.divider if divider is None else divider
    columns, summary = _easc.simulate(config, divider)
    return Run(columns, summary)


def load_model(path: Union[str, "os.PathLike[str]"]) -> Model:
    """Load and check a model file (``.yaml``): a :class:`Model` whose ``scenario`` runs.

    A file that cannot be opened raises the ``OSError`` subclass Python would
    (``FileNotFoundError``, ``PermissionError``, ``IsADirectoryError``), naming the path; a
    model that does not conform raises :class:`ModelError` with every diagnostic.
    """
    return _easc.load_model(os.fspath(path))


__all__ = [
    "COLUMNS",
    "KEYS",
    "SWEEP_KEYS",
    "Controller",
    "Down",
    "EnergyEstimator",
    "EnergySampler",
    "EnergyTank",
    "LoopController",
    "MassDamper",
    "Model",
    "ModelError",
    "Pid",
    "Run",
    "ScenarioConfig",
    "SweepResult",
    "System",
    "TickRecord",
    "Trajectory",
    "Up",
    "__version__",
    "grid",
    "load_model",
    "load_model_str",
    "plan",
    "simulate",
    "sweep",
]
