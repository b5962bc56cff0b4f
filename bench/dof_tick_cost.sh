#!/usr/bin/env bash
# The 1-DOF tick of two `easc` builds side by side in one run (`easc bench`, alternating the
# two binaries so that both see the same machine load), e.g. before and after a change to the
# list of supported dimensions (crates/easc-core/src/dimensions.rs).
#
# Usage: bench/dof_tick_cost.sh BASE_EASC NEW_EASC [rounds] [scenario]
# Prints one JSON line: the median over rounds of each binary's `ns_per_tick` (itself a median
# over 21 repeats of 200,000 ticks) and each binary's fastest round, and their ratios; with
# valgrind installed, also the instructions per tick of each binary's `easc bench` loop
# (callgrind: 220,000 minus 20,000 ticks, over 200,000), a figure the machine's load does not
# change.
set -euo pipefail
base="$1"
new="$2"
rounds="${3:-7}"
scenario="${4:-ideal}"
load="$(cut -d' ' -f1 /proc/loadavg)"
b=()
n=()
for _ in $(seq "$rounds"); do
  b+=("$("$base" bench "$scenario" --batch 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["ns_per_tick"])')")
  n+=("$("$new" bench "$scenario" --batch 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["ns_per_tick"])')")
done
instr() {
  if ! command -v valgrind >/dev/null; then echo null; return; fi
  local a z
  a=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" bench "$scenario" --repeats 1 --ticks 20000 --batch 1 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
  z=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" bench "$scenario" --repeats 1 --ticks 220000 --batch 1 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
  echo "($z - $a) / 200000" | bc -l
}
ib=$(instr "$base")
in=$(instr "$new")
python3 - "$load" "$scenario" "${b[*]}" "${n[*]}" "$ib" "$in" <<'EOF'
import json, statistics, sys
load, scenario, b, n = sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3].split()], [float(x) for x in sys.argv[4].split()]
ib, inew = (None if x == "null" else round(float(x), 2) for x in sys.argv[5:7])
mb, mn = statistics.median(b), statistics.median(n)
print(json.dumps({"scenario": scenario, "load_at_start": float(load), "rounds": len(b),
                  "base_ns_per_tick_median": mb, "new_ns_per_tick_median": mn,
                  "ratio_median": mn / mb, "base_ns_per_tick_min": min(b),
                  "new_ns_per_tick_min": min(n), "ratio_min": min(n) / min(b),
                  "base_instructions_per_tick": ib, "new_instructions_per_tick": inew}))
EOF
