#!/usr/bin/env bash
# List the compilation units that maturin's single-package builds of easc-python (the Python
# package step's wheel; the MuJoCo step's arm wheel) would compile with features other than
# those of the workspace build they follow (scripts/test-all.sh: the workspace, then the
# workspace with the arm features), i.e. what such a build recompiles. Uses cargo's unit graph
# (an unstable flag, enabled on a stable toolchain through RUSTC_BOOTSTRAP for this listing
# only; nothing is built, so MuJoCo need not be installed).
# Usage: bash scripts/check-feature-pins.sh     (exit 1 when a unit differs beyond the expected)
set -euo pipefail
cd "$(dirname "$0")/.."
graph() { RUSTC_BOOTSTRAP=1 cargo build --release -Z unstable-options --unit-graph "$@" 2>/dev/null; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
arm_features=easc-mujoco/mujoco,easc-zenoh/mujoco,easc-cli/mujoco,easc-python/mujoco
graph --workspace --lib --bins --tests --examples > "$work/workspace.json"
graph -p easc-python --features extension-module --lib > "$work/python.json"
graph --workspace --lib --bins --tests --examples --features "$arm_features" > "$work/arm-workspace.json"
graph -p easc-python --features extension-module,mujoco --lib > "$work/arm-python.json"
python3 - "$work" <<'PY'
import json, sys
from pathlib import Path
work = Path(sys.argv[1])
def units(name):
    out = {}
    for u in json.loads((work / name).read_text())["units"]:
        # the whole profile: build scripts' dependencies are built with the build-override
        # profile (other optimisation), and their features are not unified with the normal
        # build's, so the same package and mode can be two units with different features
        profile = json.dumps(u["profile"], sort_keys=True)
        key = (u["pkg_id"].split("/")[-1], u["target"]["name"], u["mode"], profile)
        out.setdefault(key, set()).add(tuple(u["features"]))
    return out
# pyo3 with extension-module, and what depends on it, are rebuilt by design
expected = ("pyo3", "numpy", "easc-python")
bad = 0
for name, base in (("python.json", "workspace.json"), ("arm-python.json", "arm-workspace.json")):
    base = units(base)
    for key, feats in sorted(units(name).items()):
        if feats <= base.get(key, set()):
            continue
        path, _, version = key[0].partition("#")
        pkg = version.split("@")[0] if "@" in version else path.split("/")[-1]
        tag = "expected" if pkg.startswith(expected) else "DIFFERS"
        bad += tag == "DIFFERS"
        print(f"{name[:-5]:10} {tag:8} {pkg} {key[1]} {key[2]}: {sorted(feats)}")
print(f"{bad} unit(s) differ beyond the expected")
sys.exit(1 if bad else 0)
PY
