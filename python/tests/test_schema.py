"""The published JSON Schema, read by an independent validator (the `jsonschema` package) on
the example models: every example names it on its first line, conforms to it, and the schema
refuses a quantity whose single unit has the wrong dimension, as the model checker does."""

import glob
import os
import re

import pytest

jsonschema = pytest.importorskip("jsonschema")
yaml = pytest.importorskip("yaml")

import easc  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCHEMA = os.path.join(ROOT, "schema", "easc-model.schema.json")
EXAMPLES = sorted(glob.glob(os.path.join(ROOT, "examples", "*.yaml")))
HEADER = re.compile(r"^# yaml-language-server: \$schema=(\S+)$")


def _validator():
    import json

    with open(SCHEMA, encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema, jsonschema.Draft202012Validator(schema)


def test_schema_id_is_a_real_uri_not_a_placeholder():
    schema, _ = _validator()
    assert schema["$id"].startswith("urn:easc:schema:model:")
    assert "invalid" not in schema["$id"] and "example" not in schema["$id"]


@pytest.mark.parametrize("path", EXAMPLES, ids=os.path.basename)
def test_every_example_names_the_schema_and_conforms(path):
    with open(path, encoding="utf-8") as f:
        first = f.readline().rstrip("\n")
        f.seek(0)
        doc = yaml.safe_load(f)
    m = HEADER.match(first)
    assert m, f"{os.path.basename(path)}: first line is {first!r}"
    target = os.path.normpath(os.path.join(os.path.dirname(path), m.group(1)))
    assert target == os.path.normpath(SCHEMA)
    _, v = _validator()
    errors = [f"{list(e.absolute_path)}: {e.message}" for e in v.iter_errors(doc)]
    assert not errors, errors


def _paper():
    with open(os.path.join(ROOT, "examples", "paper-ideal.yaml"), encoding="utf-8") as f:
        return f.read()


@pytest.mark.parametrize(
    "old, new",
    [
        ("duration: 3 s", "duration: 3 kg"),
        ("loop: 1 ms", "loop: 1 m"),
        ("kinetic_mass: 1 kg", "kinetic_mass: 1 N"),
        ("kinetic_mass: 1 kg", "kinetic_mass: 1 m"),
    ],
)
def test_a_wrong_single_unit_is_refused_by_the_schema_and_the_checker(old, new):
    text = _paper()
    assert old in text, old
    bad = text.replace(old, new, 1)
    _, v = _validator()
    assert list(v.iter_errors(yaml.safe_load(bad))), f"schema accepted {new!r}"
    with pytest.raises(easc.ModelError, match="E[0-9]+"):
        easc.load_model_str(bad, "bad.yaml")


@pytest.mark.parametrize(
    "old, new",
    [
        ("duration: 3 s", "duration: 3000 ms"),
        ("duration: 3 s", "duration: 0.05 min"),
        ("kinetic_mass: 1 kg", "kinetic_mass: 1000 g"),
        ("damping: 1 N*s/m", "damping: 1 kg/s"),
        ("damping: 1 N*s/m", "damping: 1 N s/m"),
    ],
)
def test_other_spellings_of_the_right_dimension_pass_both(old, new):
    text = _paper()
    assert old in text, old
    good = text.replace(old, new, 1)
    _, v = _validator()
    errors = [e.message for e in v.iter_errors(yaml.safe_load(good))]
    assert not errors, errors
    assert easc.load_model_str(good, "good.yaml").scenario.dof == 1
