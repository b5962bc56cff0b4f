"""The package and the examples type-check against the stubs (mypy --strict)."""

import os
import subprocess
import sys

import pytest

import easc

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PKG = os.path.dirname(easc.__file__)


def _mypy(*paths):
    pytest.importorskip("mypy")
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", *paths],
                       capture_output=True, text=True, timeout=600, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_is_strictly_typed():
    _mypy("-p", "easc")


def test_examples_type_check():
    ex = [os.path.join(REPO, "examples", f) for f in
          ("paper_scenarios.py", "friction_sweep.py", "custom_plant.py")]
    ex = [p for p in ex if os.path.exists(p)]
    if not ex:
        pytest.skip("examples not present")
    _mypy(*ex)


def test_wrong_use_is_caught_by_the_stubs(tmp_path):
    """The stubs are not Any-everything: a misuse is a type error."""
    bad = tmp_path / "bad.py"
    bad.write_text("import easc\nx: str = easc.EnergyTank(0.0).level\n"
                   "easc.ScenarioConfig.paper('fast')\n")
    pytest.importorskip("mypy")
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", str(bad)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 1
    assert "bad.py:2" in r.stdout and "bad.py:3" in r.stdout
