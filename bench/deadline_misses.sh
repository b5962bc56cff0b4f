#!/usr/bin/env bash
# How often a short real-time run of each example misses a loop deadline on this machine — the
# reason `runtime.deadline_miss` defaults to `skip` (docs/model-language.md, docs/realtime.md).
#
#   bash bench/deadline_misses.sh [runs per example] [seconds per run]   (default 10 x 0.2 s)
#
# Each run is `easc run <example> --realtime --duration S --deadline-miss skip --json` with the
# watchdog and the stall limit out of the way (as the CI runs them), so nothing but the timing
# differs between runs. A run "misses" when its loop layer has a tick that finished after its
# deadline or skipped a release: under `deadline_miss: abort` that run would have ended with an
# error. Prints one JSON object (committed as bench/deadline_misses_result.json).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-10}"
secs="${2:-0.2}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p easc-cli
bin="$target/release/easc"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
results=()
for model in examples/*.yaml; do
  missed=0; late_ticks=0; skipped=0
  for i in $(seq 1 "$runs"); do
    "$bin" run "$model" --realtime --duration "$secs" --deadline-miss skip --watchdog-ms 1000 \
      --stall-limit-ms 0 --json --out "$tmp/o" --force > "$tmp/r.json"
    read -r m s < <(python3 -c 'import json,sys; r=json.load(open(sys.argv[1]))["loop"]; print(r["deadline_misses"], r["ticks_skipped"])' "$tmp/r.json")
    late_ticks=$((late_ticks + m)); skipped=$((skipped + s))
    if [ "$m" -gt 0 ] || [ "$s" -gt 0 ]; then missed=$((missed + 1)); fi
  done
  results+=("{\"model\":\"$model\",\"runs\":$runs,\"runs_missing\":$missed,\"late_ticks\":$late_ticks,\"releases_skipped\":$skipped}")
done
joined="$(IFS=,; echo "${results[*]}")"
printf '{"machine":{"uname":"%s","nproc":%s,"load_before":"%s","load_after":"%s"},"seconds_per_run":%s,"examples":[%s]}\n' \
  "$(uname -srm)" "$(nproc)" "$load_before" "$(cut -d' ' -f1-3 /proc/loadavg)" "$secs" "$joined"
