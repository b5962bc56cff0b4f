#!/usr/bin/env python3
"""Draw the ROC curve `easc detect-sweep` wrote: `python3 scripts/plot_roc.py <out>/roc.csv
[roc.png]` (false-alarm rate against true-positive rate, one point per threshold scale)."""

from __future__ import annotations

import csv
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    src = Path(argv[1])
    dst = Path(argv[2]) if len(argv) == 3 else src.with_suffix(".png")
    try:
        rows = list(csv.DictReader(src.open()))
    except OSError as e:
        print(f"plot_roc: error: cannot read {src}: {e}", file=sys.stderr)
        return 2
    try:
        pts = sorted(
            (float(r["false_alarm_rate"]), float(r["true_positive_rate"]), r["scale"]) for r in rows
        )
    except (KeyError, ValueError) as e:
        print(f"plot_roc: error: {src} is not a roc.csv of easc detect-sweep ({e})", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], ":", color="grey", lw=1)
    ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-")
    for x, y, k in pts:
        ax.annotate(f"×{k}", (x, y), textcoords="offset points", xytext=(4, -10), fontsize=8)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("false-alarm rate (healthy runs with an event)")
    ax.set_ylabel("true-positive rate (faulty runs with an event)")
    ax.set_title("fault detector ROC (threshold scale)")
    fig.tight_layout()
    fig.savefig(dst, dpi=120)
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
