"""The `easc` console script: Rust command line + figures, Rust exit codes."""

import os
import shutil
import subprocess
import sys

import pytest

from easc import cli

PNG = b"\x89PNG\r\n\x1a\n"
REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _has_paper_files():
    ex = os.path.join(REPO, "examples")
    return os.path.isdir(ex) and any(
        f.endswith((".toml", ".json", ".yaml", ".yml", ".easc")) for f in os.listdir(ex))


def test_help_exit_code_zero(capsys):
    assert cli.main(["--help"]) == 0


def test_bad_arguments_exit_code_is_rust_code(tmp_path):
    assert cli.main(["no-such-command"]) == 2
    assert cli.main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) != 0
    assert not (tmp_path / "o" / "figure.png").exists()


def test_cli_main_binding_returns_code_and_runs():
    code, runs = cli._easc.cli_main(["easc", "--version"])
    assert code == 0 and runs == []


@pytest.mark.skipif(not _has_paper_files(), reason="the paper scenario files are not in examples/")
def test_paper_command_writes_three_figures(tmp_path):
    out = tmp_path / "out"
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        code = cli.main(["paper", "--out", str(out)])
    finally:
        os.chdir(cwd)
    assert code == 0
    for which in ("ideal", "friction", "adapted"):
        d = out / which
        assert (d / "timeseries.csv").exists() and (d / "summary.json").exists()
        with open(d / "figure.png", "rb") as f:
            assert f.read(8) == PNG
        assert os.path.getsize(d / "figure.png") > 20_000


@pytest.mark.skipif(shutil.which("easc") is None, reason="console script not installed")
def test_console_script_installed(tmp_path):
    r = subprocess.run(["easc", "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "easc" in r.stdout
    r = subprocess.run(["easc", "frobnicate"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "frobnicate" in r.stderr


def test_python_dash_m_entry(tmp_path):
    r = subprocess.run([sys.executable, "-m", "easc.cli", "--version"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0


def test_console_script_lets_ctrl_c_stop_the_command():
    """As a console script (argv from sys.argv) the command runs with the default SIGINT
    disposition, so Ctrl-C stops a long Rust run at once as it stops the Rust binary."""
    code = ("import sys, signal; from easc import cli; sys.argv = ['easc', '--version']; "
            "rc = cli.main(); print(rc, signal.getsignal(signal.SIGINT) == signal.SIG_DFL)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip().splitlines()[-1] == "0 True", r.stdout + r.stderr


def test_python_dash_m_easc(tmp_path):
    r = subprocess.run([sys.executable, "-m", "easc", "frobnicate"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "frobnicate" in r.stderr and "Usage: easc" in r.stderr
