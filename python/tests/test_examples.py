"""The example scripts under examples/ run headless and write their figures."""

import os
import subprocess
import sys

import pytest

EXAMPLES = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
PNG = b"\x89PNG\r\n\x1a\n"


def _run(script, out, *args):
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("DISPLAY", None)
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), "--out", str(out), *args],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def _png(p):
    with open(p, "rb") as f:
        return f.read(8) == PNG


@pytest.mark.skipif(not os.path.exists(os.path.join(EXAMPLES, "paper_scenarios.py")),
                    reason="examples not present")
def test_paper_scenarios(tmp_path):
    out = _run("paper_scenarios.py", tmp_path)
    for which in ("ideal", "friction", "adapted"):
        assert _png(tmp_path / f"{which}.png")
        assert which in out


def test_friction_sweep(tmp_path):
    out = _run("friction_sweep.py", tmp_path, "-n", "200")
    assert _png(tmp_path / "friction_sweep.png")
    assert "200 scenarios" in out
    import numpy as np

    d = np.load(tmp_path / "friction_sweep.npz")
    assert d["plant_damping"].shape == (200,)


def test_custom_plant(tmp_path):
    out = _run("custom_plant.py", tmp_path, "--coulomb", "0.3")
    assert _png(tmp_path / "custom_plant.png")
    # the tank sees the unmodelled Coulomb work over the 1 m move: about -Fc * 1 m
    line = [l for l in out.splitlines() if l.startswith("Coulomb")][0]
    emin = float(line.split("window")[1].split("J")[0])
    assert abs(emin - (-0.3)) < 0.02
