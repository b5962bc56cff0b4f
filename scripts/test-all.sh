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
# graphviz renders the diagrams; valgrind counts the tick's instructions and memory
# operations (tests/hostile/test_bench_memops.py)
if ! command -v dot >/dev/null 2>&1 || ! command -v valgrind >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    (apt-get update -qq && apt-get install -y -qq graphviz valgrind >/dev/null) || echo "warning: graphviz or valgrind not installed; the tests that need them will say so"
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
bash scripts/test-arm.sh

step "done"
