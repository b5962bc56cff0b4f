"""The >>> examples in every docstring (Python modules and the compiled module) run."""

import doctest
import importlib
import inspect

import pytest

import easc

MODULES = ["easc", "easc._easc", "easc.plot", "easc.results", "easc.sweep", "easc.testing", "easc.cli"]


def _docstrings(mod):
    yield mod.__name__, mod.__doc__ or ""
    for name, obj in vars(mod).items():
        if name.startswith("__"):
            continue
        if getattr(obj, "__module__", None) not in (mod.__name__,):
            continue
        yield f"{mod.__name__}.{name}", getattr(obj, "__doc__", "") or ""
        if inspect.isclass(obj):
            for an, av in vars(obj).items():
                d = getattr(av, "__doc__", None)
                if d and not an.startswith("__"):
                    yield f"{mod.__name__}.{name}.{an}", d


def _cases():
    for m in MODULES:
        mod = importlib.import_module(m)
        for name, doc in _docstrings(mod):
            if ">>>" in doc:
                yield pytest.param(m, name, doc, id=name)


@pytest.mark.parametrize("module, name, doc", list(_cases()))
def test_docstring_examples(module, name, doc):
    parser = doctest.DocTestParser()
    globs = {"easc": easc}
    globs.update(vars(importlib.import_module(module)))
    test = parser.get_doctest(doc, globs, name, module, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} failing example(s) in {name}"


def test_there_are_examples():
    assert len(list(_cases())) >= 15


def test_every_public_name_is_documented():
    missing = []
    for name in easc.__all__:
        obj = getattr(easc, name)
        if isinstance(obj, (list, str)):
            continue
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for an, av in vars(obj).items():
                if an.startswith("_"):
                    continue
                if not (getattr(av, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{an}")
    for mod in ("easc.plot", "easc.testing", "easc.sweep", "easc.cli"):
        m = importlib.import_module(mod)
        for an, av in vars(m).items():
            if an.startswith("_") or getattr(av, "__module__", None) != mod:
                continue
            if callable(av) and not (av.__doc__ or "").strip():
                missing.append(f"{mod}.{an}")
    assert not missing, missing
