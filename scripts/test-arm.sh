#!/usr/bin/env bash
# The MuJoCo arm's tests (scripts/test-all.sh runs this as its last step): sets up MuJoCo,
# Pinocchio and example-robot-data in a venv (scripts/setup-mujoco.sh), builds the workspace with
# the arm features, lints it, runs easc-mujoco's tests and the arm tests under tests/arm with
# the arm-featured easc (kept as target/release/easc-arm) and Python extension.
# Usage: bash scripts/test-arm.sh        (exit code non-zero on any failure)
set -euo pipefail
cd "$(dirname "$0")/.."
eval "$(bash scripts/setup-mujoco.sh)"
arm_target="${CARGO_TARGET_DIR:-target}/release"
# the featured build below replaces target/release/easc; the default one (which needs no
# libmujoco) is put back when this script ends, whatever the outcome
if [ -x "$arm_target/easc" ]; then
  cp "$arm_target/easc" "$arm_target/easc.default"
  trap 'mv -f "$arm_target/easc.default" "$arm_target/easc"' EXIT
fi
arm_features=easc-mujoco/mujoco,easc-zenoh/mujoco,easc-cli/mujoco,easc-python/mujoco
# maturin's wheels must reuse the workspace builds (else CI rebuilds some 40 crates)
bash scripts/check-feature-pins.sh
# the whole workspace once more, resolved as above plus the arm features, so that only the
# crates that host the arm (easc-mujoco, easc-zenoh, easc-cli, easc-python, easc-ros2) and
# mujoco-rs are checked and built again; a single package's build would resolve other
# features and rebuild dozens of shared crates
cargo clippy --release --workspace --all-targets -q --features "$arm_features" -- -D warnings
cargo build --release --workspace --lib --bins --tests --examples --features "$arm_features" \
  --message-format json-render-diagnostics > "$arm_target/arm-build.json"
# the tests that need the feature: all of easc-mujoco's, and the Zenoh nodes' per-tick paths
# with the arm (the rest ran above); each test binary from its package's folder, as cargo runs it
python3 scripts/run-test-binaries.py "$arm_target/arm-build.json" easc-mujoco easc-zenoh:no_alloc
# the easc command hosting the arm (type: mujoco models) in run, run --realtime, serve and
# launch, kept as easc-arm; target/release/easc is the default build's again afterwards
cp "$arm_target/easc" "$arm_target/easc-arm"
# the Python extension hosting the arm, into the arm venv (its easc-cli, easc-zenoh and
# easc-mujoco are the build above's: same features, see scripts/check-feature-pins.sh; pyo3 is
# built for the venv's Python)
rm -rf "$arm_target/arm-wheel"
python3 -m maturin build --release -q --features extension-module,mujoco --auditwheel skip \
  -i "$EASC_ARM_PYTHON" --out "$arm_target/arm-wheel"
"$EASC_ARM_PYTHON" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps \
  "$arm_target"/arm-wheel/easc-*.whl
EASC_ARM_BIN="$arm_target/easc-arm" "$EASC_ARM_PYTHON" -m pytest -q -rs tests/arm

