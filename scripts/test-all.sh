#!/usr/bin/env bash
# Run every test of easc on a fresh machine: installs what it needs (Python packages from PyPI,
# Graphviz from Debian), builds the Rust workspace once in release mode, runs the Rust tests,
# installs the Python package from that same build and runs the Python tests, then the MuJoCo
# arm (its own crate feature, with MuJoCo installed into a venv by scripts/setup-mujoco.sh).
# Usage: bash scripts/test-all.sh        (exit code non-zero on any failure)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

step() { printf '\n=== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "tools"
if ! command -v dot >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    (apt-get update -qq && apt-get install -y -qq graphviz >/dev/null) || echo "warning: graphviz not installed; diagram rendering tests will say so"
  fi
fi
python3 -m pip install -q --disable-pip-version-check \
  "maturin>=1.16,<2" "numpy>=1.24" "matplotlib>=3.6" "pytest>=7" "hypothesis>=6" "mypy>=1.8" \
  "mcap>=1.2" "mcap-ros2-support>=0.5" "rosbags==0.11.9" "eclipse-zenoh>=1.10,<1.11" "pandas>=2" "polars>=1" "dask[distributed]>=2024.1" 2>&1 | grep -v "Running pip as the 'root' user" || true

step "format and lints"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -q -- -D warnings

step "Rust tests (release build, reused by the Python package)"
# one build of every target with the features `cargo test` resolves (dev-dependencies
# included); the C ABI and ROS 2 steps repeat this same command, a no-op then, so nothing is
# rebuilt with other features
cargo build --release --workspace --lib --bins --tests --examples
cargo test --release --workspace --no-fail-fast

step "Python package from the same build"
python3 -m pip install -q --disable-pip-version-check --no-build-isolation . 2>&1 | grep -v "Running pip as the 'root' user" || true

step "Python tests"
python3 -m pytest -q python/tests crates/easc-zenoh/tests

step "Hostile suite (CLI, Python and network driven with bad inputs)"
python3 -m pytest -q tests/hostile

step "C ABI: the C++ host's GoogleTest tests against easc run (same release build)"
bash scripts/test-capi.sh

step "ROS 2 bridge against Eclipse Cyclone DDS from PyPI (easc-ros2 was built, linted and unit-tested with the workspace above)"
python3 -m pip install -q --disable-pip-version-check "cyclonedds==11.0.1" 2>&1 | grep -v "Running pip as the 'root' user" || true
test -x target/release/easc-ros2 || cargo build --release --workspace --lib --bins --tests --examples
python3 -m pytest -q tests/ros2

step "MuJoCo arm (crates/easc-mujoco with its feature; MuJoCo, Pinocchio, example-robot-data in a venv)"
eval "$(bash scripts/setup-mujoco.sh)"
arm_target="${CARGO_TARGET_DIR:-target}/release"
arm_features=easc-mujoco/mujoco,easc-zenoh/mujoco,easc-cli/mujoco,easc-python/mujoco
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
# launch, kept as easc-arm. The default build's easc, which the other steps tested, is
# replaced by it; running this script again rebuilds it in the first step.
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

step "done"
