#!/usr/bin/env bash
# Two builds of easc-core's `examples/tick_steps` (System::step alone, no CLI around it) side
# by side: for each round, the CPU time (perf task-clock) of 5,000,000 ticks of each binary,
# pinned to the machine's last CPU, the order swapped every other round so that both see the
# same machine. Prints one line per scenario: each binary's median and fastest ns per tick
# and the ratios second/first.
#
# Usage: bench/tick_steps_side_by_side.sh <base tick_steps> <new tick_steps> [rounds] [scenario...]
#        (defaults: 9 rounds; ideal friction adapted; needs perf and python3)
#   e.g. a base commit's `cargo build --release -p easc-core --example tick_steps` copied away,
#   against this checkout's target/release/examples/tick_steps; or the C loop of
#   bench/c_tick/paper_tick.c (`cc -O2 -o paper_tick bench/c_tick/paper_tick.c -lm`), which takes
#   the same arguments (ideal and friction only).
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "usage: $0 <base tick_steps> <new tick_steps> [rounds] [scenario...]" >&2
  exit 2
fi
a="$1"
b="$2"
rounds="${3:-9}"
shift $(($# < 3 ? $# : 3))
scenarios=("$@")
[ "${#scenarios[@]}" -gt 0 ] || scenarios=(ideal friction adapted)
for e in "$a" "$b"; do
  [ -x "$e" ] || { echo "$e: not an executable" >&2; exit 2; }
done
command -v perf >/dev/null || { echo "needs perf" >&2; exit 2; }
pin=()
if command -v taskset >/dev/null; then
  pin=(taskset -c "$(($(nproc) - 1))")
fi
cpu() { # CPU ns per tick of `$1 $2 5000000`
  perf stat -x, -e task-clock "${pin[@]}" "$1" "$2" 5000000 2>&1 >/dev/null |
    python3 -c 'import sys; print(float(sys.stdin.read().split(",")[0]) * 1e6 / 5e6)'
}
echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
for s in "${scenarios[@]}"; do
  ra=()
  rb=()
  for i in $(seq "$rounds"); do
    if [ $((i % 2)) = 1 ]; then
      ra+=("$(cpu "$a" "$s")")
      rb+=("$(cpu "$b" "$s")")
    else
      rb+=("$(cpu "$b" "$s")")
      ra+=("$(cpu "$a" "$s")")
    fi
  done
  python3 - "$s" "${ra[*]}" "${rb[*]}" <<'PY'
import statistics, sys
s, a, b = sys.argv[1], [float(x) for x in sys.argv[2].split()], [float(x) for x in sys.argv[3].split()]
ma, mb = statistics.median(a), statistics.median(b)
print(f"{s}: first {ma:.2f} ns/tick (min {min(a):.2f}), second {mb:.2f} ns/tick (min {min(b):.2f}), "
      f"ratio second/first median {mb / ma:.3f}, min {min(b) / min(a):.3f} ({len(a)} rounds)")
PY
done
echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"
