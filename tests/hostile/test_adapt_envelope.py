"""The adaptation envelope sweep (bench/adapt_envelope.py, docs/adaptation.md) at reduced size:
the command the docs show, run on the real binary, its table read back and checked."""

import csv
import os
import subprocess
import sys

from conftest import ROOT


def test_sweep_reduced_writes_table_and_figure(easc_bin, tmp_path):
    stem = tmp_path / "env"
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--policy", "tank_servo",
         "guaranteed", "--levels", "reduced", "--out", str(stem), "--easc", str(easc_bin)],
        capture_output=True, text=True, timeout=110,
    )
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(stem.with_suffix(".csv"))))
    # 5 points x 2 policies x every profile (the default)
    assert len(rows) == 5 * 2 * 2
    assert {r["profile"] for r in rows} == {"linear", "minimum_jerk"}
    for r in rows:
        share = float(r["e_tank_min_J"]) / float(r["budget_J"])
        assert abs(share - float(r["e_tank_min_share"])) < 1e-12
        if r["policy"] == "guaranteed":
            # the law's claim: within 1 % of the budget below the floor, goal reached
            assert share >= -0.01, r
            assert r["holds"] == "True", r
            assert float(r["goal_reached_s"]) < 1.5 + 1.2 * float(r["friction_ratio"]), r
    # the paper's servo fails at least the three fast corners of the reduced set, per profile
    for prof in ("linear", "minimum_jerk"):
        servo = [r for r in rows if r["policy"] == "tank_servo" and r["profile"] == prof]
        assert sum(r["holds"] == "False" for r in servo) >= 3, servo
    assert stem.with_suffix(".png").stat().st_size > 10_000
    md = stem.with_suffix(".md").read_text()
    assert md.count("\n| guaranteed | linear |") == 5
    assert md.count("\n| guaranteed | minimum_jerk |") == 5


def test_sweep_samples_only_the_profiles_asked(easc_bin, tmp_path):
    stem = tmp_path / "mj"
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--policy", "guaranteed",
         "--profiles", "minimum_jerk", "--levels", "reduced", "--no-figure", "--out", str(stem),
         "--easc", str(easc_bin)],
        capture_output=True, text=True, timeout=110,
    )
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(stem.with_suffix(".csv"))))
    assert [r["profile"] for r in rows] == ["minimum_jerk"] * 5
    assert "guaranteed minimum_jerk: 5/5 points hold" in p.stdout
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--profiles", "trapezoid",
         "--out", str(tmp_path / "x"), "--easc", str(easc_bin)],
        capture_output=True, text=True, timeout=30,
    )
    assert p.returncode == 2 and "--profiles" in p.stderr and "trapezoid" in p.stderr
    assert not os.path.exists(tmp_path / "x.csv")


def test_sweep_refuses_a_missing_binary(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--levels", "reduced",
         "--out", str(tmp_path / "x"), "--easc", str(tmp_path / "nope")],
        capture_output=True, text=True, timeout=30,
    )
    assert p.returncode != 0 and "no easc binary" in p.stderr
    assert not os.path.exists(tmp_path / "x.csv")


def test_random_points_inside_the_envelope_hold(easc_bin, tmp_path):
    # points the grid does not sample, drawn log-uniform inside the envelope (fixed seed)
    stem = tmp_path / "rnd"
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--policy", "guaranteed",
         "--levels", "random", "--samples", "12", "--seed", "7", "--no-figure",
         "--out", str(stem), "--easc", str(easc_bin)],
        capture_output=True, text=True, timeout=110,
    )
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(stem.with_suffix(".csv"))))
    assert len(rows) == 12 * 2
    # every point lies inside the envelope, and not on the grid's levels
    for r in rows:
        assert 0.3 <= float(r["speed_mps"]) <= 3.0 and 1.0 <= float(r["friction_ratio"]) <= 10.0
        assert 0.2 <= float(r["mass_kg"]) <= 20.0 and 0.1 <= float(r["period_ms"]) <= 10.0
        assert 1 <= int(r["divider"]) <= 10
        assert float(r["e_tank_min_share"]) >= -0.01, r
        assert r["holds"] == "True", r
    assert len({r["mass_kg"] for r in rows}) == 12
    p = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "adapt_envelope.py"), "--levels", "random",
         "--samples", "0", "--out", str(tmp_path / "y"), "--easc", str(easc_bin)],
        capture_output=True, text=True, timeout=30,
    )
    assert p.returncode != 0 and "--samples" in p.stderr
    assert not os.path.exists(tmp_path / "y.csv")
