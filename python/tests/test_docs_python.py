"""Every ```python block of docs/python.md runs, in order, in one namespace (as a reader
pasting them into one session would), from a scratch folder that has the repository's
examples/."""

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOC = os.path.join(ROOT, "docs", "python.md")


def _blocks():
    with open(DOC, encoding="utf-8") as f:
        text = f.read()
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_doc_has_python_blocks():
    assert len(_blocks()) >= 5


def test_every_python_block_runs(tmp_path, monkeypatch):
    os.symlink(os.path.join(ROOT, "examples"), tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__main__"}
    for i, code in enumerate(_blocks()):
        try:
            exec(compile(code, f"docs/python.md block {i + 1}", "exec"), ns)
        except Exception as e:  # noqa: BLE001 - name the block
            pytest.fail(f"docs/python.md block {i + 1} failed: {type(e).__name__}: {e}\n{code}")
    # the figures the blocks promise
    for png in ("friction.png", "sweep.png"):
        assert (tmp_path / png).stat().st_size > 10_000, png
