#!/usr/bin/env python3
"""Figures of the arm scenarios (issue 11) from the folders the example writes:

    python3 scripts/plot_arm.py <runs> [<img-dir>]

`<runs>/<scenario>/` (timeseries.csv, end_effector.csv, summary.json) for each of ideal,
payload, adapted, obstacle and cartesian, written by
`cargo run --release --features easc-mujoco/mujoco --example arm -- examples/arm-<scenario>.yaml <runs>/<scenario>`.
Writes `<img-dir>/arm-<scenario>.png` (default docs/img): joint angles against their setpoints,
the end effector's path in the x–z plane (with the obstacle box and the contact, and the
Cartesian waypoints), the tank (with the detector's events and, when the plan is time-scaled,
the rate).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

SCENARIOS = ("ideal", "payload", "adapted", "obstacle", "cartesian")


def read(d: Path):
    with (d / "timeseries.csv").open() as f:
        ts = list(csv.DictReader(f))
    with (d / "end_effector.csv").open() as f:
        ee = list(csv.DictReader(f))
    return ts, ee, json.loads((d / "summary.json").read_text())


def figure(name: str, d: Path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    ts, ee, s = read(d)
    t = [float(r["t"]) for r in ts]
    n = s["dimension"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for i in range(n):
        line = ax[0].plot(t, [float(r[f"x_{i}"]) for r in ts], lw=1.2, label=f"q{i + 1}")[0]
        ax[0].plot(t, [float(r[f"sp_{i}"]) for r in ts], "--", lw=0.8, color=line.get_color())
    ax[0].set(xlabel="t [s]", ylabel="joint angle [rad]", title="joint angles (dashed: setpoints)")
    ax[0].legend(fontsize=7, ncol=2)

    x = [float(r["x"]) for r in ee]
    z = [float(r["z"]) for r in ee]
    ax[1].plot(x, z, lw=1.5, label="end effector")
    ax[1].plot(x[0], z[0], "o", color="k", label="start")
    ax[1].plot(x[-1], z[-1], "s", color="k", label="end")
    ob = s["reality"].get("obstacle")
    if ob:
        c, h = ob["centre_m"], ob["half_size_m"]
        ax[1].add_patch(Rectangle((c[0] - h[0], c[2] - h[2]), 2 * h[0], 2 * h[2],
                                  color="tab:red", alpha=0.3, label="obstacle (x-z section)"))
        touch = [(x[k], z[k]) for k, r in enumerate(ee) if int(r["contacts"]) > 0]
        if touch:
            ax[1].plot(*zip(*touch), ".", color="tab:red", ms=3, label="in contact")
    poses = [w["pose_m"] for w in s["plan"] if w.get("pose_m")]
    if poses:
        ax[1].plot([p[0] for p in poses], [p[2] for p in poses], "x", color="tab:orange", ms=9, mew=2,
                   label="Cartesian waypoint")
    ax[1].set(xlabel="x [m]", ylabel="z [m]", title="end-effector path (x-z plane)")
    ax[1].set_aspect("equal", adjustable="datalim")
    ax[1].legend(fontsize=7)

    ax[2].plot(t, [float(r["E_tank"]) for r in ts], color="tab:green", label="E_tank")
    ax[2].axhline(0.0, color="k", lw=0.5)
    window = [float(r["t"]) for r in ts if r["in_window"] in ("1", "true")]
    if window:
        ax[2].axvline(window[-1], color="grey", ls=":", label="budget window ends")
    for k, e in enumerate(ev for ev in s["events"] if ev["kind"] == "contact"):
        ax[2].axvline(e["t_s"], color="tab:red", lw=0.8, label="contact detected" if k == 0 else None)
    rate = [float(r["rate"]) for r in ts]
    if s.get("adaptation", "none") != "none":
        r2 = ax[2].twinx()
        r2.plot(t, rate, color="tab:purple", lw=0.8)
        r2.set_ylabel("rate (purple)")
    ax[2].set(xlabel="t [s]", ylabel="E_tank [J]", title="tank")
    ax[2].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"{s['scenario']}: {s['robot']}")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    runs = Path(argv[1])
    img = Path(argv[2]) if len(argv) == 3 else Path(__file__).resolve().parents[1] / "docs" / "img"
    missing = [str(runs / n / "summary.json") for n in SCENARIOS if not (runs / n / "summary.json").is_file()]
    if missing:
        print(f"plot_arm: error: missing {', '.join(missing)} (run the example first)", file=sys.stderr)
        return 2
    try:
        img.mkdir(parents=True, exist_ok=True)
        for n in SCENARIOS:
            out = img / f"arm-{n}.png"
            figure(n, runs / n, out)
            print(f"wrote {out}")
    except (OSError, KeyError, ValueError) as e:
        print(f"plot_arm: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
