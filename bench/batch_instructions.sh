#!/usr/bin/env bash
# Instructions per lane-tick of the batch kernel (easc_core::batch), counted by valgrind's
# callgrind: the difference between 808 and 8 lanes of the paper's friction scenario made
# batchable (crates/easc-core/examples/batch_steps.rs), divided by 800 lanes x the ticks, so that
# set-up cancels. Unlike a timing, the machine's load does not change this figure. Valgrind
# has no AVX-512: this counts the AVX2 variant of the kernel.
#
#   bench/batch_instructions.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p easc-core --example batch_steps
exe="${CARGO_TARGET_DIR:-target}/release/examples/batch_steps"
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$exe" "$1" 2>&1 >/dev/null |
    sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
ticks=$("$exe" 8 | sed -n 's/.* x \([0-9]*\) ticks.*/\1/p')
a=$(count 8)
z=$(count 808)
echo "batch kernel: $(((z - a) / (800 * ticks))) instructions per lane-tick ($ticks ticks)"
