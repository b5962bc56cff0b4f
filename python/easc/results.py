"""Results of :func:`easc.simulate` and :func:`easc.sweep` as objects that also convert to data
frames.

* :class:`Run` -- the ``(columns, summary)`` pair of one simulation (still a tuple, so
  ``cols, summary = easc.simulate(cfg)`` works), with :meth:`Run.to_pandas` and
  :meth:`Run.to_polars`.
* :class:`SweepResult` -- the per-scenario arrays of a sweep (a read-only mapping of name to
  array, one entry per scenario) with the run's metadata apart in :attr:`SweepResult.meta`.

pandas and polars are optional: they are imported only by the conversion that needs them.
"""

from __future__ import annotations

import importlib
from typing import Any, Dict, Iterator, List, Mapping, NamedTuple, Tuple

import numpy as np

#: Long-format layout: the columns that carry one value per degree of freedom.
VECTOR_COLUMNS: Tuple[str, ...] = ("sp", "x", "x_model", "v", "F")


def _module(name: str) -> Any:
    """An optional dependency, imported when a conversion asks for it."""
    try:
        return importlib.import_module(name)
    except ImportError:
        raise ImportError(
            f"this conversion needs `{name}`: pip install {name}"
        ) from None


def _dof(columns: Mapping[str, Any]) -> int:
    for name in VECTOR_COLUMNS:
        if name in columns:
            a = np.asarray(columns[name])
            return 1 if a.ndim == 1 else int(a.shape[1])
    return 1


def _frame_columns(columns: Mapping[str, Any], long: bool) -> Dict[str, np.ndarray]:
    """The columns of a data frame of one run, in the order of ``columns``.

    ``long``: one row per (tick, DOF), with a ``tick`` and a ``dof`` column; per-tick values
    are repeated on each DOF's row. Otherwise one row per tick, vector columns split as in
    ``timeseries.csv`` (``sp_0``, ``sp_1``, ...; ``sp`` alone for one DOF).
    """
    t = np.asarray(columns["t"]) if "t" in columns else None
    ticks = len(t) if t is not None else len(np.asarray(next(iter(columns.values()))))
    n = _dof(columns)
    out: Dict[str, np.ndarray] = {}
    if long:
        out["tick"] = np.repeat(np.arange(ticks, dtype=np.int64), n)
        out["dof"] = np.tile(np.arange(n, dtype=np.int64), ticks)
    for name, values in columns.items():
        a = np.asarray(values)
        vector = name in VECTOR_COLUMNS
        if long:
            out[name] = a.reshape(ticks, n).ravel() if vector else np.repeat(a, n)
        elif vector and a.ndim == 2:
            for i in range(a.shape[1]):
                out[f"{name}_{i}"] = a[:, i]
        else:
            out[name] = a
    return out


class Run(NamedTuple):
    """One simulation: its time series and its summary (as ``summary.json``).

    A tuple, so ``cols, summary = easc.simulate(cfg)`` keeps working.

    Examples
    --------
    >>> import easc
    >>> run = easc.simulate(easc.ScenarioConfig.paper("ideal"))
    >>> cols, summary = run
    >>> run.columns["E_tank"].shape, run.summary is summary
    ((3001,), True)
    """

    columns: Dict[str, np.ndarray]
    summary: Dict[str, Any]

    @property
    def dof(self) -> int:
        """Degrees of freedom of the run."""
        return _dof(self.columns)

    def to_pandas(self, long: bool = True) -> Any:
        """The time series as a :class:`pandas.DataFrame`.

        Parameters
        ----------
        long : bool, default True
            One row per tick and degree of freedom (columns ``tick``, ``dof``, then every
            signal; per-DOF signals ``sp``, ``x``, ``x_model``, ``v``, ``F`` hold that DOF's
            value, the others repeat on each DOF's row). ``False``: one row per tick, per-DOF
            signals split into ``sp_0``, ``sp_1``, ... as in ``timeseries.csv``.

        Examples
        --------
        >>> import easc
        >>> cfg = easc.ScenarioConfig(start=[0.0, 0.0, 0.0], waypoints=[([1.0, 0.5, -0.5], 1.0)])
        >>> df = easc.simulate(cfg).to_pandas()
        >>> df.shape, list(df.columns[:4])
        ((9003, 15), ['tick', 'dof', 't', 'sp'])
        >>> easc.simulate(cfg).to_pandas(long=False).shape
        (3001, 23)
        >>> float(df[df.dof == 2].sp.iloc[-1])
        -0.5
        """
        return _module("pandas").DataFrame(_frame_columns(self.columns, long))

    def to_polars(self, long: bool = True) -> Any:
        """The time series as a :class:`polars.DataFrame` (layout as :meth:`to_pandas`)."""
        return _module("polars").DataFrame(_frame_columns(self.columns, long))


class SweepResult(Mapping[str, np.ndarray]):
    """The result of :func:`easc.sweep`: one array per swept parameter and per summary figure,
    each with one entry per scenario (``r["e_tank_min_window_J"]``), and the run's metadata
    apart in :attr:`meta` (``method``, ``ticks_total``, ``elapsed_s``, ``kernel_s``,
    ``threads``, ``scenario_ticks_per_s``, ``chunks``).

    A read-only mapping: ``dict(r)``, ``list(r)``, ``r.keys()`` hold per-scenario arrays only.
    """

    def __init__(
        self, columns: Dict[str, np.ndarray], meta: Dict[str, Any], params: List[str]
    ) -> None:
        self._columns = columns
        #: Metadata of the sweep (not per scenario).
        self.meta: Dict[str, Any] = meta
        #: Names of the swept parameters, in the order given.
        self.params: List[str] = params

    def __getitem__(self, key: str) -> np.ndarray:
        try:
            return self._columns[key]
        except KeyError:
            hint = " (a metadata field: use `.meta[...]`)" if key in self.meta else ""
            raise KeyError(
                f"`{key}` is not a per-scenario column of this sweep{hint}; columns: "
                f"{', '.join(self._columns)}"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @property
    def scenarios(self) -> int:
        """Number of scenarios."""
        for a in self._columns.values():
            return int(len(a))
        return 0

    def __repr__(self) -> str:
        return (
            f"SweepResult({self.scenarios} scenarios, params={self.params}, "
            f"method={self.meta.get('method')!r})"
        )

    def to_pandas(self) -> Any:
        """One row per scenario: the swept parameters, then every figure."""
        return _module("pandas").DataFrame(dict(self._columns))

    def to_polars(self) -> Any:
        """One row per scenario (as :meth:`to_pandas`)."""
        return _module("polars").DataFrame(dict(self._columns))
