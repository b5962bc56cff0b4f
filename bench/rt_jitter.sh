#!/usr/bin/env bash
# Real-time jitter and deadline-miss figures of the easc executor on this machine, as JSON.
#
#   bash bench/rt_jitter.sh [seconds]      (default 10 s per run)
#
# Runs the paper's adapted scenario against the simulated plant (easc-runtime example
# `rt_bench`): 1 kHz and 10 kHz at normal priority, the same with SCHED_FIFO 80 + mlockall
# (when the OS refuses, the run says so in its "rt" field and carries on at normal priority),
# and 10 kHz SCHED_FIFO with MCAP recording on, to compare the loop's compute time with and
# without recording. Prints one JSON object: {"machine": ..., "runs": [...]}; the human-readable
# reports of each run go to stderr.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-10}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p easc-runtime --example rt_bench
bin="$target/release/examples/rt_bench"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
runs=()
run() { # label, args...
  local label="$1"; shift
  echo "== $label" >&2
  local out
  out="$("$bin" --seconds "$secs" "$@")"
  runs+=("{\"label\":\"$label\",\"result\":$out}")
}
run "1kHz normal"            --hz 1000  --divider 10
run "10kHz normal"           --hz 10000 --divider 100
run "1kHz SCHED_FIFO"        --hz 1000  --divider 10  --fifo 80 --mlockall
run "10kHz SCHED_FIFO"       --hz 10000 --divider 100 --fifo 80 --mlockall
run "10kHz SCHED_FIFO + rec" --hz 10000 --divider 100 --fifo 80 --mlockall --record "$tmp/rt.mcap"
joined="$(IFS=,; echo "${runs[*]}")"
printf '{"machine":{"uname":"%s","nproc":%s,"load_before":"%s"},"seconds_per_run":%s,"runs":[%s]}\n' \
  "$(uname -srm)" "$(nproc)" "$(cut -d' ' -f1-3 /proc/loadavg)" "$secs" "$joined"
