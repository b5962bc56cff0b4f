#!/usr/bin/env bash
# Peak memory of a long streamed `easc run`: the paper's ideal scenario stretched to
# DURATION seconds at its 1 kHz loop (default 1e5 s = 100,000,001 ticks), timeseries.csv
# streamed to disk, summary computed as the run goes.
#
#   bash bench/long_run.sh            # 1e8 ticks (about 11 GB of CSV, a few minutes)
#   DURATION=1000 bash bench/long_run.sh
#
# Prints the ticks run, the CSV size, the wall time and the maximum resident set size
# measured by /usr/bin/time -v (GNU time). The output folder is removed afterwards unless
# KEEP=1. Needs the release binary (cargo build --release -p easc-cli) or EASC_BIN.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
easc="${EASC_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/easc}"
duration="${DURATION:-1e5}"
work="$(mktemp -d "${TMPDIR:-/tmp}/easc-long-run.XXXXXX")"
trap '[ "${KEEP:-0}" = 1 ] || rm -rf "$work"' EXIT
sed "s/^duration: 3 s/duration: $duration s/" "$root/examples/paper-ideal.yaml" >"$work/long.yaml"
grep -q "^duration: $duration s" "$work/long.yaml"
/usr/bin/time -v "$easc" run "$work/long.yaml" -o "$work/out" 2>"$work/time.txt" >/dev/null || {
    cat "$work/time.txt" >&2
    exit 1
}
rss_kb=$(awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); print $2}' "$work/time.txt")
wall=$(awk '/Elapsed \(wall clock\)/ {print $NF}' "$work/time.txt")
ticks=$(python3 -c "import json,sys; print(int(json.load(open(sys.argv[1]))['figures']['ticks']))" "$work/out/summary.json")
status=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['run']['status'])" "$work/out/summary.json")
csv_bytes=$(stat -c %s "$work/out/timeseries.csv")
rows=$(($(wc -l <"$work/out/timeseries.csv") - 1))
echo "duration_s=$duration ticks=$ticks csv_rows=$rows status=$status csv_bytes=$csv_bytes wall=$wall max_rss_kB=$rss_kb"
[ "$rows" = "$ticks" ] || { echo "CSV rows differ from the summary's ticks" >&2; exit 1; }
[ "$status" = complete ] || { echo "run did not complete" >&2; exit 1; }
