"""The suite's own helpers refuse what they must: a crash exit or a panic report fails."""

import subprocess

import pytest

from conftest import assert_clean, run


def test_a_good_model_checks(easc_bin):
    proc = run(["check", "examples/paper-ideal.yaml"], cwd=str(__import__("conftest").ROOT))
    assert_clean(proc, allowed=(0,))


@pytest.mark.parametrize("code", [101, 134, 139, -6, -11])
def test_crash_exits_are_refused(code):
    proc = subprocess.CompletedProcess(["easc"], code, stdout="", stderr="error: x\n")
    with pytest.raises(AssertionError):
        assert_clean(proc)


def test_panic_report_is_refused():
    proc = subprocess.CompletedProcess(["easc"], 1, stdout="", stderr="thread 'main' panicked at x\n")
    with pytest.raises(AssertionError):
        assert_clean(proc)
