"""Every Python entry point that takes a model path raises the OSError subclass Python's own
`open()` would for a file it cannot open (docs/python.md, issue 13: "A missing file raises
FileNotFoundError"), naming the path.

Found by the audit: `easc.load_model` and `easc.simulate` raised FileNotFoundError (the Python
wrapper opened the file first), but `easc.plan(path)` (and the extension's own
`_easc.load_model`) raised ValueError for a missing file and for a directory."""

import pytest

easc = pytest.importorskip("easc")
from easc import plot  # noqa: E402


def entry_points():
    return {
        "load_model": easc.load_model,
        "simulate": easc.simulate,
        "plan": easc.plan,
        "plan_max_speed": lambda p: easc.plan(p, max_speed=True),
        "_easc.load_model": easc._easc.load_model,
    }


@pytest.mark.parametrize("name", sorted(entry_points()))
def test_a_missing_model_is_file_not_found(tmp_path, name):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(FileNotFoundError) as e:
        entry_points()[name](missing)
    assert e.value.filename == str(missing)
    assert e.value.errno == 2


@pytest.mark.parametrize("name", sorted(entry_points()))
def test_a_directory_is_is_a_directory(tmp_path, name):
    with pytest.raises(IsADirectoryError) as e:
        entry_points()[name](tmp_path)
    assert e.value.filename == str(tmp_path)


@pytest.mark.parametrize("fn", [plot.read_csv, plot.read_run, plot.paper_figure])
def test_plot_readers_raise_file_not_found(tmp_path, fn):
    with pytest.raises(FileNotFoundError):
        fn(tmp_path / "nope")
