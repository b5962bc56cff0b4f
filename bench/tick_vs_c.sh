#!/usr/bin/env bash
# The paper's 1-DOF tick in easc (`easc bench`) next to the same arithmetic written by hand in
# C (bench/c_tick/paper_tick.c), in one run, alternating the two so that both see the same
# machine load. First checks that both compute the same run (final tank equal to the last
# digit after 4.2 million ticks), then prints one JSON line: the median over rounds of each
# side's ns per tick (each itself a median over 21 repeats of 200,000 ticks), the fastest
# round of each, their ratios, and with valgrind installed the instructions per tick of each
# (callgrind: 220,000 minus 20,000 ticks, over 200,000), which the machine's load does not
# change.
#
# Usage: bench/tick_vs_c.sh [rounds] [ideal|friction] [EASC]   (needs cc, python3)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-7}"
scenario="${2:-ideal}"
target="${CARGO_TARGET_DIR:-target}"
easc="${3:-$target/release/easc}"
if [ "$#" -lt 3 ]; then
  cargo build -q --release -p easc-cli
fi
cargo build -q --release -p easc-core --example tick_steps
c="$target/paper_tick"
cc -O2 -o "$c" bench/c_tick/paper_tick.c -lm
# the same run: the final tank of the C loop and of System::step after 4,200,000 ticks
ce=$("$c" "$scenario" 4200000 | python3 -c 'import json,sys; print(repr(json.load(sys.stdin)["e_tank"]))')
re=$("$target/release/examples/tick_steps" "$scenario" 4200000 | python3 -c 'import sys; print(repr(float(sys.stdin.read())))')
if [ "$ce" != "$re" ]; then
  echo "the C loop and easc disagree: final tank $ce J (C) vs $re J (easc)" >&2
  exit 1
fi
load="$(cut -d' ' -f1 /proc/loadavg)"
r=()
k=()
for _ in $(seq "$rounds"); do
  r+=("$("$easc" bench "$scenario" --batch 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["ns_per_tick"])')")
  k+=("$("$c" "$scenario" 200000 21 | python3 -c 'import json,sys; print(json.load(sys.stdin)["ns_per_tick"])')")
done
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
if command -v valgrind >/dev/null; then
  ir=$(( ($(count "$easc" bench "$scenario" --repeats 1 --ticks 220000 --batch 1) - $(count "$easc" bench "$scenario" --repeats 1 --ticks 20000 --batch 1)) / 200000 ))
  ic=$(( ($(count "$c" "$scenario" 220000) - $(count "$c" "$scenario" 20000)) / 200000 ))
else
  ir=null
  ic=null
fi
python3 - "$load" "$scenario" "${r[*]}" "${k[*]}" "$ir" "$ic" "$re" <<'PY'
import json, statistics, sys
load, scenario = float(sys.argv[1]), sys.argv[2]
r = [float(x) for x in sys.argv[3].split()]
k = [float(x) for x in sys.argv[4].split()]
ir, ic = (None if x == "null" else int(x) for x in sys.argv[5:7])
mr, mk = statistics.median(r), statistics.median(k)
print(json.dumps({
    "scenario": scenario, "load_at_start": load, "rounds": len(r),
    "same_final_tank_J": float(sys.argv[7]),
    "easc_ns_per_tick_median": mr, "c_ns_per_tick_median": mk, "ratio_median": mr / mk,
    "easc_ns_per_tick_min": min(r), "c_ns_per_tick_min": min(k), "ratio_min": min(r) / min(k),
    "easc_instructions_per_tick": ir, "c_instructions_per_tick": ic,
    "ratio_instructions": None if ir is None or ic is None else ir / ic,
}))
PY
