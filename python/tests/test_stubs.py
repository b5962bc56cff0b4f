"""The hand-written stubs match the compiled module."""

import inspect
import os
import subprocess
import sys

import pytest

import easc
from easc import _easc

STUB = os.path.join(os.path.dirname(easc.__file__), "_easc.pyi")


def test_stub_and_marker_installed():
    assert os.path.exists(STUB)
    assert os.path.exists(os.path.join(os.path.dirname(easc.__file__), "py.typed"))


def test_stubtest():
    pytest.importorskip("mypy")
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "easc._easc"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


def test_stub_names_match_runtime():
    """Independent of mypy: every public name and method in the stub exists at runtime and
    vice versa."""
    import ast

    with open(STUB) as f:
        tree = ast.parse(f.read())
    stub = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            stub[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            stub[node.name] = None
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            stub[node.target.id] = None
    runtime = {n for n in dir(_easc) if not n.startswith("__") or n == "__version__"}
    assert set(k for k in stub if not k.startswith("_") or k in ("_panic_for_tests", "__version__")) == runtime
    for name, methods in stub.items():
        if methods is None:
            continue
        cls = getattr(_easc, name)
        rt = {n for n in vars(cls) if not n.startswith("__")}
        st = {m for m in methods if not m.startswith("__")}
        assert st == rt, name


def test_package_all():
    for n in easc.__all__:
        assert hasattr(easc, n), n
