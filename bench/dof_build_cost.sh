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
# (DOF_BENCH_WARM=0 skips this when they are known to be built)
if [ "${DOF_BENCH_WARM:-1}" != 0 ]; then
  cargo build --release -q -p easc-cli
  cargo build --release -q -p easc-python --features extension-module
fi

# wall-clock and CPU (user + system, of cargo and every rustc it ran) seconds
rebuild() {
  touch crates/easc-core/src/lib.rs
  local TIMEFORMAT='%R %U %S'
  { time cargo build --release -q "$@" >/dev/null 2>&1; } 2>&1 | awk '{printf "%.1f %.1f", $1, $2 + $3}'
}
read -r cli_s cli_cpu <<<"$(rebuild -p easc-cli)"
read -r py_s py_cpu <<<"$(rebuild -p easc-python --features extension-module)"
cli_bytes=$(stat -c %s "$target/release/easc")
so_bytes=$(stat -c %s "$target/release/lib_easc.so")
printf '{"label":"%s","load_at_start":%s,"rebuild_easc_cli_s":%s,"rebuild_easc_cli_cpu_s":%s,"rebuild_easc_python_s":%s,"rebuild_easc_python_cpu_s":%s,"easc_bytes":%d,"lib_easc_so_bytes":%d}\n' \
  "$label" "$load" "$cli_s" "$cli_cpu" "$py_s" "$py_cpu" "$cli_bytes" "$so_bytes"
