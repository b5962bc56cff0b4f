#!/usr/bin/env bash
# 10 kHz streaming over Zenoh on loopback for 60 s with zero lost messages.
#
# The paper's ideal scenario with a 100 us loop period for 60 s (600,001 ticks): `serve loop`
# on the clock at 10 kHz (it never waits for a setpoint: --grace-ms 0), `serve sequence
# --pipelined` answering every state report at once with the next setpoint (it does not wait
# for the acknowledgement of the previous one, so both directions stream at 10 kHz).
# Lost messages are counted from the sequence numbers on both sides (setpoints skipped by the
# loop's ledger, state reports missing at the sequence node); the budget ledger must match
# exactly. Exit status 1 if anything was lost.
#
# Usage: bench/net_stream.sh [seconds=60] [period_s=1e-4]
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
PERIOD=${2:-1e-4}
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release -q -p easc-zenoh
BIN=$TARGET/release/easc-zenoh
OUT=$(mktemp -d)
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$BIN" serve loop --paper ideal --period "$PERIOD" --duration "$SECS" --listen "tcp/127.0.0.1:$PORT" \
  --grace-ms 0 --watchdog-ms 500 --exit-on-end --max-seconds $((SECS * 3 + 30)) --quiet \
  --report "$OUT/loop.json" &
LOOP=$!
"$BIN" serve sequence --paper ideal --period "$PERIOD" --duration "$SECS" \
  --pipelined --connect "tcp/127.0.0.1:$PORT" --listen "tcp/127.0.0.1:0" --quiet \
  --report "$OUT/sequence.json"
wait $LOOP
python3 - "$OUT" <<'PY'
import json, sys, os
out = sys.argv[1]
s = json.load(open(os.path.join(out, "sequence.json")))
l = json.load(open(os.path.join(out, "loop.json")))
sent = s["ticks"] + 1  # setpoints + the end-of-plan message
lost_down = sent - l["accepted"]
lost_up = s["lost_reports"]
print(f"net_stream: {l['ticks']} loop ticks, {sent} setpoints sent, {l['accepted']} accepted "
      f"(skipped {l['skipped_sequence_numbers']}), {l['up_sent']} state reports sent, "
      f"{s['reports']} received, lost down {lost_down}, lost up {lost_up}")
print(f"  deadline misses {l['late_ticks']} (max lateness {l['max_lateness_s']*1e3:.2f} ms), "
      f"setpoints after the grace time {l['grace_expired']}, credited = sent: {s['credited_equals_sent']}")
ok = lost_down == 0 and lost_up == 0 and l["skipped_sequence_numbers"] == 0 and s["credited_equals_sent"]
print("net_stream: zero lost messages" if ok else "net_stream: MESSAGES LOST")
sys.exit(0 if ok else 1)
PY
rm -rf "$OUT"
