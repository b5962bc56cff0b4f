"""Draw docs/img/energy-safety.png from `easc run` outputs: the paper's friction scenario
without and with the loop layer's passivity limiter, and the ideal run's battery account.

    python3 docs/scripts/energy_safety_figure.py [--easc target/release/easc] [-o docs/img/energy-safety.png]
"""

import argparse
import csv
import os
import subprocess
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def run(easc, stem, out):
    subprocess.run([easc, "run", str(ROOT / "examples" / f"{stem}.yaml"), "-o", str(out)], check=True,
                   capture_output=True)
    rows = list(csv.DictReader(open(out / "timeseries.csv")))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def main():
    ap = argparse.ArgumentParser()
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    ap.add_argument("--easc", default=str(target / "release" / "easc"))
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "img" / "energy-safety.png"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        off = run(a.easc, "paper-friction", tmp / "off")
        on = run(a.easc, "paper-friction-passivity", tmp / "on")
        bat = run(a.easc, "paper-ideal-battery", tmp / "bat")
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(off["t"], off["x"], label="x, no limiter")
    ax[0].plot(on["t"], on["x"], label="x, passivity limiter")
    ax[0].plot(on["t"], on["sp"], "k:", label="setpoint")
    ax[0].set(xlabel="t [s]", ylabel="position [m]", title="friction 3x, no adaptation")
    ax[0].legend(fontsize=8)
    ax[1].plot(off["t"], off["E_tank"], label="E_tank, no limiter")
    ax[1].plot(on["t"], on["E_tank"], label="E_tank, limiter (floor 0 J)")
    ax[1].axhline(0.0, color="k", lw=0.5)
    ax[1].set(xlabel="t [s]", ylabel="energy [J]", title="tank level")
    ax[1].legend(fontsize=8)
    ax[2].plot(bat["t"], bat["battery"], label="battery charge (eta = 0.9)")
    ax[2].set(xlabel="t [s]", ylabel="energy [J]", title="ideal run: battery account")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(a.out)


if __name__ == "__main__":
    main()
