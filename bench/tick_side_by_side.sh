#!/usr/bin/env bash
# Two easc binaries' 1-DOF tick (`easc bench <scenario> --batch 1`) side by side in one run:
# for each round and each of the paper scenarios ideal, friction and adapted, the first binary
# then the second (the order swapped every other round), so that both see the same machine
# load. Prints the load average before and after, then one line per scenario: the median over
# rounds of each binary's ns per tick (each itself the median of `--repeats` repeats of
# 200,000 ticks), the fastest round of each, and the ratios new/base.
#
# With `perf` installed, each round also measures both binaries' CPU time per tick (perf stat's
# task-clock over `easc bench <s> --repeats 5 --ticks 1000000 --batch 1`, set-up included,
# divided by the 5e6 ticks): the time the process ran, which other processes on a loaded
# machine change less than the wall clock; printed as medians over rounds and their ratio.
#
# With `taskset` installed, every run is pinned to the machine's last CPU, so that neither
# binary migrates between cores mid-run (on this 2-vCPU machine that halves the spread).
#
# Usage: bench/tick_side_by_side.sh <base-easc> <new-easc> [rounds] [repeats]
#        (defaults: 9 rounds of 21 repeats; needs python3)
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "usage: $0 <base-easc> <new-easc> [rounds] [repeats]" >&2
  exit 2
fi
base="$1"
new="$2"
rounds="${3:-9}"
repeats="${4:-21}"
for b in "$base" "$new"; do
  [ -x "$b" ] || { echo "$b: not an executable" >&2; exit 2; }
done
pin=()
if command -v taskset >/dev/null; then
  pin=(taskset -c "$(($(nproc) - 1))")
fi
ns() {
  "${pin[@]}" "$1" bench "$2" --batch 1 --repeats "$repeats" |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["ns_per_tick"])'
}
cpu() { # CPU ns per tick, or "nan" without perf
  if command -v perf >/dev/null; then
    perf stat -x, -e task-clock "${pin[@]}" "$1" bench "$2" --repeats 5 --ticks 1000000 --batch 1 2>&1 >/dev/null |
      python3 -c 'import sys; print(float(sys.stdin.read().split(",")[0]) * 1e6 / 5e6)'
  else
    echo nan
  fi
}
echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
declare -A res cpus
for r in $(seq "$rounds"); do
  for s in ideal friction adapted; do
    if [ $((r % 2)) = 1 ]; then
      res[base,$s]+="$(ns "$base" "$s") "
      res[new,$s]+="$(ns "$new" "$s") "
      cpus[base,$s]+="$(cpu "$base" "$s") "
      cpus[new,$s]+="$(cpu "$new" "$s") "
    else
      res[new,$s]+="$(ns "$new" "$s") "
      res[base,$s]+="$(ns "$base" "$s") "
      cpus[new,$s]+="$(cpu "$new" "$s") "
      cpus[base,$s]+="$(cpu "$base" "$s") "
    fi
  done
done
echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"
for s in ideal friction adapted; do
  python3 - "$s" "$rounds" "${res[base,$s]}" "${res[new,$s]}" "${cpus[base,$s]}" "${cpus[new,$s]}" <<'PY'
import math, statistics, sys
s, rounds = sys.argv[1], int(sys.argv[2])
b, n, cb, cn = ([float(x) for x in a.split()] for a in sys.argv[3:7])
mb, mn = statistics.median(b), statistics.median(n)
line = (f"{s}: base {mb:.2f} ns/tick (min {min(b):.2f}), new {mn:.2f} ns/tick (min {min(n):.2f}), "
        f"ratio new/base median {mn / mb:.3f}, min {min(n) / min(b):.3f} ({rounds} rounds)")
mcb, mcn = statistics.median(cb), statistics.median(cn)
if not math.isnan(mcb):
    line += f"; CPU time base {mcb:.2f}, new {mcn:.2f} ns/tick, ratio {mcn / mcb:.3f}"
print(line)
PY
done
