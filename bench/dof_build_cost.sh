#!/usr/bin/env bash
# What the supported dimensions (easc-core/src/dimensions.rs) cost at build time: the release
# rebuild time of the workspace crates after a change to easc-core (third-party crates stay
# built), and the sizes of the `easc` binary and the Python extension module (lib_easc.so).
#
# Usage: bench/dof_build_cost.sh [label]      (run in a worktree; uses $CARGO_TARGET_DIR,
#                                              default ./target)
# Prints one JSON line. Run it on two commits, one after the other, on an idle machine; the
# load average at the start is printed so that runs on a shared machine can be compared.
set -euo pipefail
cd "$(dirname "$0")/.."
label="${1:-$(git rev-parse --short HEAD)}"
target="${CARGO_TARGET_DIR:-$PWD/target}"
export CARGO_TARGET_DIR="$target"
load="$(cut -d' ' -f1 /proc/loadavg)"

# bring third-party crates up to date first, so only the workspace crates are timed
cargo build --release -q -p easc-cli
cargo build --release -q -p easc-python --features extension-module

rebuild() {
  touch crates/easc-core/src/lib.rs
  local t0 t1
  t0=$(date +%s.%N)
  cargo build --release -q "$@"
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc
}
cli_s=$(rebuild -p easc-cli)
py_s=$(rebuild -p easc-python --features extension-module)
cli_bytes=$(stat -c %s "$target/release/easc")
so_bytes=$(stat -c %s "$target/release/lib_easc.so")
printf '{"label":"%s","load_at_start":%s,"rebuild_easc_cli_s":%.1f,"rebuild_easc_python_s":%.1f,"easc_bytes":%d,"lib_easc_so_bytes":%d}\n' \
  "$label" "$load" "$cli_s" "$py_s" "$cli_bytes" "$so_bytes"
