#!/usr/bin/env bash
# Round-trip latency setpoint -> loop controller -> feedback over Zenoh on loopback, at 1 kHz.
#
# Two processes: `serve loop --on-message` (the loop ticks as soon as a setpoint arrives, so the
# figure is the link + both nodes' processing, not the wait for the next period) and
# `serve sequence --pace-us 1000` (one setpoint per millisecond; each round trip is timed from
# the put of the setpoint to the arrival of the state report that acknowledges it).
# Prints p50 / p99 / p99.9 / max in microseconds (target: p50 <= 60 us, p99 <= 250 us).
#
# The loop node ticks inside Zenoh's subscriber callback (no hand-off to another thread).
# Settings (environment; the defaults are the configuration the latency target is stated for):
#   LOWLATENCY=1 (default) Zenoh's low-latency transport (no QoS pipeline); 0: the default one
#   CPULAT=0     (default) both nodes hold /dev/cpu_dma_latency at this many µs while they run
#                (0: idle CPUs poll instead of halting; needs root); CPULAT= (empty): not held
#   RT=50        (default) both nodes' threads under SCHED_FIFO at this priority (needs root);
#                RT= (empty): normal scheduling
#   CPU=1        (default) both nodes' threads on this one CPU (a message wakes its receiver on
#                the CPU that sent it: no cross-CPU wake-up); CPU= (empty): any CPU
#   SPIN=1       the sequence node busy-polls while it awaits each acknowledgement (at most one
#                round trip per setpoint); refused with RT on a single CPU
#
# Usage: [LOWLATENCY=0|1] [CPULAT=<us>|] [RT=<prio>|] [CPU=<n>|] [SPIN=1] bench/net_latency.sh [seconds=10]
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-10}
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release -q -p easc-zenoh
BIN=$TARGET/release/easc-zenoh
OUT=$(mktemp -d)
EXTRA=()
LOWLATENCY=${LOWLATENCY-1}
CPULAT=${CPULAT-0}
RT=${RT-50}
CPU=${CPU-1}
SPIN=${SPIN:-0}
# --spin busy-polls the sequence node; an --on-message loop never polls (and refuses it)
SEQ_EXTRA=()
if [ "$SPIN" = 1 ]; then SEQ_EXTRA+=(--spin); fi
if [ "$LOWLATENCY" = 1 ]; then EXTRA+=(--low-latency); fi
if [ -n "$CPULAT" ]; then EXTRA+=(--cpu-latency-us "$CPULAT"); fi
if [ -n "$RT" ]; then EXTRA+=(--realtime "$RT"); fi
if [ -n "$CPU" ]; then EXTRA+=(--cpu "$CPU"); fi
export LOWLATENCY CPULAT RT CPU SPIN
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$BIN" serve loop --paper ideal --duration "$SECS" --on-message --listen "tcp/127.0.0.1:$PORT" \
  --exit-on-end --max-seconds $((SECS * 3 + 30)) --quiet --report "$OUT/loop.json" "${EXTRA[@]}" &
LOOP=$!
"$BIN" serve sequence --paper ideal --duration "$SECS" --pace-us 1000 \
  --connect "tcp/127.0.0.1:$PORT" --listen "tcp/127.0.0.1:0" --quiet --report "$OUT/sequence.json" "${EXTRA[@]}" "${SEQ_EXTRA[@]}"
wait $LOOP
python3 - "$OUT" <<'PY'
import json, sys, os
out = sys.argv[1]
s = json.load(open(os.path.join(out, "sequence.json")))
l = json.load(open(os.path.join(out, "loop.json")))
rt = s["round_trip_us"]
e = os.environ.get
mode = ("sequence busy-polling" if e("SPIN") == "1" else "blocking") + (
    ", low-latency transport" if e("LOWLATENCY") == "1" else ", default transport") + (
    f", cpu latency {e('CPULAT')} us" if e("CPULAT") else ", cpu idle states free") + (
    f", SCHED_FIFO {e('RT')}" if e("RT") else "") + (
    f", both on CPU {e('CPU')}" if e("CPU") else "")
load = open("/proc/loadavg").read().split()[:3]
print(f"net_latency ({mode}): {rt['count']} round trips at 1 kHz on loopback: "
      f"p50 {rt['p50']:.1f} us, p99 {rt['p99']:.1f} us, p99.9 {rt['p999']:.1f} us, max {rt['max']:.1f} us")
print(f"  load average {' '.join(load)}; ledger: credited = sent: {s['credited_equals_sent']}, lost reports {s['lost_reports']}, "
      f"skipped setpoints {l['skipped_sequence_numbers']}")
PY
rm -rf "$OUT"
