"""The ``easc`` console script: the Rust command line, then a figure for every run it wrote.

The command itself (argument parsing, running scenarios, writing ``timeseries.csv`` and
``summary.json``) is the Rust ``easc_cli`` crate, called through ``easc._easc.cli_main``;
this wrapper only draws ``figure.png`` (paper Fig. 8-10 layout) into each run folder and
returns the Rust exit code unchanged.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
from typing import Optional, Sequence

from . import _easc


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the ``easc`` command line and draw the figures of the runs it wrote.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code of the Rust command (0 = success); 1 if a figure could not be drawn
        after an otherwise successful command.
    """
    if argv is None:
        # As a console script: let Ctrl-C stop the command at once, as it stops the Rust
        # binary (Python's own handler would only run after the Rust call returns).
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    args = list(sys.argv[1:] if argv is None else argv)
    if "EASC_EXE" not in os.environ:
        # `easc launch` starts `<this command> serve ...` processes; this process is Python.
        exe = shutil.which("easc")
        if exe:
            os.environ["EASC_EXE"] = exe
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        code, runs = _easc.cli_main(["easc", *args])
    except RuntimeError as e:  # a Rust panic, already converted to a clean error
        print(f"easc: {e}", file=sys.stderr)
        return 101
    if runs:
        # the command draws files only: the file backend, whatever the session has (a
        # command, not a library call: the caller's matplotlib state is not ours to keep)
        import matplotlib

        matplotlib.use("Agg")
        from .plot import paper_figure

        for run in runs:
            path = os.path.join(run, "figure.png")
            try:
                paper_figure(run, path)
            except Exception as e:  # noqa: BLE001 - report and keep the other figures
                print(f"easc: could not draw {path}: {e}", file=sys.stderr)
                if code == 0:
                    code = 1
            else:
                print(f"wrote {path}")
    return int(code)


def _entry() -> None:  # pragma: no cover - `python -m easc.cli`
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    _entry()
