"""Figures with matplotlib, drawn on new figures or on axes you pass (``ax=``).

The module never changes matplotlib's backend: figures go wherever your configuration sends
them (a window, a notebook, or Agg on a headless machine, which matplotlib picks by itself).

* :func:`paper_figure` -- one run laid out like the paper's Fig. 8-10: positions of setpoint,
  robot model and robot on the left; energy budget per tick and tank level on the right.
* :func:`sweep_figure` -- a sweep: minimum tank level in the budget window and energy spent
  against the swept parameter (e.g. real friction), so a fault-detection threshold can be read
  off the picture.
* :func:`read_run` -- the columns and summary of a run folder written by ``easc run``.
"""

from __future__ import annotations

import csv
import json
import os
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np

Columns = Dict[str, np.ndarray]
RunLike = Union[str, "os.PathLike[str]", Mapping[str, Any], Tuple[Mapping[str, Any], Mapping[str, Any]]]

_VECTOR = ("sp", "x", "x_model", "v", "F")


def _pyplot() -> Any:
    import matplotlib.pyplot as plt

    return plt


def _two_axes(ax: Any, what: str, size: Tuple[float, float]) -> Tuple[Any, Any, Any, bool]:
    """``(figure, left, right, owned)``: a new 1x2 figure, or the pair of axes given."""
    if ax is None:
        fig, (a, b) = _pyplot().subplots(1, 2, figsize=size, constrained_layout=True)
        return fig, a, b, True
    try:
        a, b = ax
    except (TypeError, ValueError):
        raise TypeError(
            f"{what}: `ax` must be a pair of matplotlib Axes (left, right), "
            f"e.g. `fig.subplots(1, 2)`; got {type(ax).__name__}"
        ) from None
    for x in (a, b):
        if not hasattr(x, "plot") or not hasattr(x, "figure"):
            raise TypeError(f"{what}: `ax` must hold matplotlib Axes, got {type(x).__name__}")
    return a.figure, a, b, False


def _finish(fig: Any, path: Optional[Union[str, "os.PathLike[str]"]], owned: bool) -> None:
    if path is not None:
        fig.savefig(os.fspath(path), dpi=110)
        if owned:
            _pyplot().close(fig)


def read_csv(path: Union[str, "os.PathLike[str]"]) -> Columns:
    """Read a ``timeseries.csv`` into a dict of arrays.

    Vector columns of an N-DOF run (``sp_0, sp_1, ...``) are joined into one ``(ticks, N)``
    array named ``sp``; ``in_window`` becomes a boolean array.

    Parameters
    ----------
    path : path-like
        The CSV file (header row, then one row per tick).

    Returns
    -------
    dict of str to numpy.ndarray

    Examples
    --------
    >>> import io, os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> p = os.path.join(d, "timeseries.csv")
    >>> with open(p, "w") as f:
    ...     _ = f.write("t,sp_0,sp_1,in_window\\n0,1,2,1\\n0.001,3,4,0\\n")
    >>> cols = read_csv(p)
    >>> cols["sp"].shape, cols["in_window"].tolist()
    ((2, 2), [True, False])
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{os.fspath(path)}: empty file, expected a header row") from None
        rows = [r for r in reader if r]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise ValueError(
                f"{os.fspath(path)}: line {i + 2} has {len(r)} fields, the header has {len(header)}"
            )
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    raw = {name: data[:, j] for j, name in enumerate(header)}
    cols: Columns = {}
    for name in header:
        base, _, idx = name.rpartition("_")
        if base in _VECTOR and idx.isdigit():
            continue
        cols[name] = raw[name]
    for base in _VECTOR:
        parts = sorted(
            (int(n.rpartition("_")[2]), n)
            for n in header
            if n.rpartition("_")[0] == base and n.rpartition("_")[2].isdigit()
        )
        if parts and base not in cols:
            cols[base] = np.column_stack([raw[n] for _, n in parts])
    if "in_window" in cols:
        cols["in_window"] = cols["in_window"] != 0
    return cols


def read_run(run_dir: Union[str, "os.PathLike[str]"]) -> Tuple[Columns, Dict[str, Any]]:
    """Columns and summary figures of a run folder (``timeseries.csv`` + ``summary.json``).

    Returns
    -------
    (columns, figures) : tuple of (dict, dict)
        ``figures`` are the summary's figures of merit (the ``"figures"`` object of
        ``summary.json`` when present, else the whole file); empty if there is no summary.
    """
    cols = read_csv(os.path.join(run_dir, "timeseries.csv"))
    summary: Dict[str, Any] = {}
    sp = os.path.join(run_dir, "summary.json")
    if os.path.exists(sp):
        with open(sp) as f:
            raw = json.load(f)
        summary = dict(raw.get("figures", raw)) if isinstance(raw, dict) else {}
        if isinstance(raw, dict) and "scenario" in raw:
            summary.setdefault("scenario", raw["scenario"])
    return cols, summary


def _as_run(run: RunLike) -> Tuple[Mapping[str, Any], Mapping[str, Any]]:
    if isinstance(run, (str, os.PathLike)):
        return read_run(run)
    if isinstance(run, tuple) and len(run) == 2:
        return run[0], run[1]
    if isinstance(run, Mapping):
        return run, {}
    raise TypeError(
        "expected a run folder, a dict of columns, or a (columns, summary) tuple, "
        f"got {type(run).__name__}"
    )


def _window_end(cols: Mapping[str, Any], summary: Mapping[str, Any]) -> Optional[float]:
    w = summary.get("window_end_s")
    if isinstance(w, (int, float)):
        return float(w)
    if "in_window" in cols:
        inw = np.asarray(cols["in_window"], dtype=bool)
        if inw.any():
            return float(np.asarray(cols["t"])[np.nonzero(inw)[0][-1]])
    return None


def paper_figure(
    run: RunLike,
    path: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    title: Optional[str] = None,
    ax: Any = None,
) -> Any:
    """Draw one run like the paper's Fig. 8-10 and optionally save it.

    Left panel: setpoint ``sp``, robot model ``x_model`` and robot ``x`` against time (one line
    per degree of freedom). Right panel: ``E_tank`` [J] (left axis) and the budget per tick
    ``dH_budget`` [mJ] (right axis), with the end of the budget window marked.

    Parameters
    ----------
    run : path-like, dict, or tuple
        A run folder written by ``easc run``, a dict of columns (as returned by
        :func:`easc.simulate`), or the ``(columns, summary)`` tuple itself.
    path : path-like, optional
        Where to write the PNG. Nothing is written if omitted.
    title : str, optional
        Figure title (default: the scenario name, if known).
    ax : pair of matplotlib.axes.Axes, optional
        Draw into these (positions, energy) instead of a new figure: for a panel of a larger
        figure of your own. A figure passed this way is saved (with ``path``) but not closed.

    Returns
    -------
    matplotlib.figure.Figure
        The new figure, or the one holding ``ax``.

    Examples
    --------
    >>> import os, tempfile, easc
    >>> from easc.plot import paper_figure
    >>> out = os.path.join(tempfile.mkdtemp(), "fig.png")
    >>> fig = paper_figure(easc.simulate(easc.ScenarioConfig.paper("ideal")), out)
    >>> os.path.getsize(out) > 10_000
    True
    >>> import matplotlib.pyplot as plt
    >>> mine = plt.figure()
    >>> left, right = mine.subplots(1, 2)
    >>> paper_figure(easc.simulate(easc.ScenarioConfig.paper("ideal")), ax=(left, right)) is mine
    True
    >>> len(left.get_lines()), plt.close(mine)
    (3, None)
    """
    cols, summary = _as_run(run)
    for need in ("t", "sp", "x", "x_model", "dH_budget", "E_tank"):
        if need not in cols:
            raise ValueError(f"run has no `{need}` column (has: {', '.join(sorted(cols))})")
    t = np.asarray(cols["t"], dtype=float)
    fig, ax_x, ax_e, owned = _two_axes(ax, "paper_figure", (11.0, 4.2))

    def lines(name: str) -> np.ndarray:
        a = np.asarray(cols[name], dtype=float)
        return a.reshape(len(t), -1)

    sp, xm, x = lines("sp"), lines("x_model"), lines("x")
    n = sp.shape[1]
    for i in range(n):
        if n == 1:
            suffix, c_sp, c_m, c_x, ls_m = "", "0.35", "tab:blue", "tab:orange", "-"
        else:  # one colour per DOF; the line style tells setpoint / model / robot apart
            suffix, ls_m = f"[{i}]", ":"
            c_sp = c_m = c_x = f"C{i % 10}"
        ax_x.plot(t, sp[:, i], "--", color=c_sp, lw=1.2, label=f"setpoint sp{suffix}")
        ax_x.plot(t, xm[:, i], ls_m, color=c_m, lw=1.6, label=f"robot model x_model{suffix}")
        ax_x.plot(t, x[:, i], "-", color=c_x, lw=1.2, alpha=0.85 if n > 1 else 1.0,
                  label=f"robot x{suffix}")
    ax_x.set_xlabel("t [s]")
    ax_x.set_ylabel("position [m]")
    ax_x.set_title("positions")
    ax_x.grid(True, alpha=0.3)
    ax_x.legend(loc="lower right", fontsize=8)

    e_tank = np.asarray(cols["E_tank"], dtype=float)
    budget = np.asarray(cols["dH_budget"], dtype=float)
    ax_e.plot(t, e_tank, color="tab:red", lw=1.5, label="E_tank [J]")
    ax_e.axhline(0.0, color="0.5", lw=0.8)
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("E_tank [J]", color="tab:red")
    ax_e.grid(True, alpha=0.3)
    ax_b = ax_e.twinx()
    ax_b.plot(t, budget * 1e3, color="tab:green", lw=1.0, alpha=0.8, label="dH_budget [mJ]")
    ax_b.set_ylabel("dH_budget per tick [mJ]", color="tab:green")
    we = _window_end(cols, summary)
    handles = ax_e.get_lines()[:1] + ax_b.get_lines()[:1]
    if we is not None:
        handles.append(ax_e.axvline(we, color="k", ls=":", lw=1.2, label=f"window end {we:.3g} s"))
    ax_e.legend(handles=handles, labels=[h.get_label() for h in handles], loc="best", fontsize=8)
    ax_e.set_title("energy budget and tank")
    name = title if title is not None else summary.get("scenario")
    if name:
        if owned:
            fig.suptitle(str(name))
        else:
            ax_x.set_title(f"{name}: positions")
    _finish(fig, path, owned)
    return fig


def sweep_figure(
    result: Mapping[str, Any],
    x: str,
    path: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    xlabel: Optional[str] = None,
    threshold: Optional[float] = None,
    ax: Any = None,
) -> Any:
    """Plot a sweep: min ``E_tank`` in the budget window and energy spent against ``x``.

    Parameters
    ----------
    result : dict of str to numpy.ndarray
        The result of :func:`easc.sweep` (needs ``x``, ``e_tank_min_window_J``,
        ``energy_exchanged_J`` and ``budget_sent_J``).
    x : str
        The swept parameter to put on the horizontal axis, e.g. ``"plant_damping"``.
    path : path-like, optional
        Where to write the PNG.
    xlabel : str, optional
        Axis label (default: ``x``).
    threshold : float, optional
        A tank level to mark as a horizontal line (e.g. a fault-detection threshold) [J].
    ax : pair of matplotlib.axes.Axes, optional
        Draw into these (tank minimum, energy) instead of a new figure (saved with ``path``,
        not closed).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np, easc
    >>> from easc.plot import sweep_figure
    >>> r = easc.sweep(easc.ScenarioConfig.paper("friction"),
    ...                {"plant_damping": np.linspace(0.5, 5, 8)}, progress=False)
    >>> fig = sweep_figure(r, "plant_damping")
    >>> len(fig.axes)
    2
    """
    for need in (x, "e_tank_min_window_J", "energy_exchanged_J", "budget_sent_J"):
        if need not in result:
            raise ValueError(f"sweep result has no `{need}` (has: {', '.join(sorted(result))})")
    xs = np.asarray(result[x], dtype=float)
    order = np.argsort(xs, kind="stable")
    xs = xs[order]
    fig, a1, a2, owned = _two_axes(ax, "sweep_figure", (11.0, 4.0))
    a1.plot(xs, np.asarray(result["e_tank_min_window_J"])[order], ".", ms=3, color="tab:red")
    a1.axhline(0.0, color="0.5", lw=0.8)
    if threshold is not None:
        a1.axhline(threshold, color="k", ls="--", lw=1.0, label=f"threshold {threshold:g} J")
        a1.legend(fontsize=8)
    a1.set_xlabel(xlabel or x)
    a1.set_ylabel("min E_tank in budget window [J]")
    a1.set_title("tank minimum")
    a1.grid(True, alpha=0.3)
    a2.plot(xs, np.asarray(result["energy_exchanged_J"])[order], ".", ms=3,
            color="tab:orange", label="energy spent (Σ dH_ex)")
    a2.plot(xs, np.asarray(result["budget_sent_J"])[order], "-", lw=1.0,
            color="tab:green", label="budget sent (Σ dH_budget)")
    a2.set_xlabel(xlabel or x)
    a2.set_ylabel("energy [J]")
    a2.set_title("energy spent")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=8)
    _finish(fig, path, owned)
    return fig
