#!/usr/bin/env python3
"""Validate model files against schema/easc-model.schema.json (needs PyYAML and jsonschema).

Usage: validate-schema.py [--expect-invalid] FILE...
Exit 0 if every file validates (or, with --expect-invalid, if every file is rejected)."""
import json, pathlib, sys

import jsonschema
import yaml

root = pathlib.Path(__file__).resolve().parents[3]
schema = json.loads((root / "schema" / "easc-model.schema.json").read_text())
jsonschema.Draft202012Validator.check_schema(schema)
validator = jsonschema.Draft202012Validator(schema)
args = sys.argv[1:]
expect_invalid = "--expect-invalid" in args
files = [a for a in args if a != "--expect-invalid"]
bad = 0
for f in files:
    doc = yaml.safe_load(open(f))
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.path))
    if expect_invalid:
        if not errors:
            print(f"{f}: accepted by the schema, expected a rejection")
            bad += 1
    elif errors:
        bad += 1
        for e in errors:
            print(f"{f}: {'/'.join(map(str, e.path))}: {e.message}")
print(f"{len(files) - bad}/{len(files)} as expected")
sys.exit(1 if bad else 0)
