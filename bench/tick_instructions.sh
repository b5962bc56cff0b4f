#!/usr/bin/env bash
# Instructions per System tick (paper friction and adapted scenarios), counted by valgrind's
# callgrind: the difference between 220,000 and 20,000 ticks, divided by 200,000, so that set-up
# cancels. Unlike a timing, the machine's load does not change this figure.
# Usage: bench/tick_instructions.sh            (needs valgrind)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p easc-core --example tick_steps
exe="${CARGO_TARGET_DIR:-target}/release/examples/tick_steps"
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$exe" "$1" "$2" 2>&1 |
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
for s in friction adapted; do
    a=$(count "$s" 20000)
    b=$(count "$s" 220000)
    echo "$s: $(( (b - a) / 200000 )) instructions per tick"
done
