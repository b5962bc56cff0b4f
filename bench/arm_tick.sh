#!/usr/bin/env bash
# The MuJoCo arm's tick cost (issue 11): runs the criterion bench of crates/easc-mujoco and prints
# the controller's own work per 7-DOF tick (full tick − the two MuJoCo steps) and its share of
# the two MuJoCo steps, from criterion's mean estimates.
# Usage: bash bench/arm_tick.sh   (needs scripts/setup-mujoco.sh's packages; installs them)
set -euo pipefail
cd "$(dirname "$0")/.."
eval "$(bash scripts/setup-mujoco.sh)"
target="${CARGO_TARGET_DIR:-target}"
cargo bench -q -p easc-mujoco --features mujoco --bench arm_tick -- --noplot >&2
python3 - "$target/criterion/arm_tick" <<'PY'
import json, sys, os
d = sys.argv[1]
mean = lambda n: json.load(open(os.path.join(d, n, "new", "estimates.json")))["mean"]["point_estimate"]
full, steps, steer = mean("full_system_tick"), mean("two_mujoco_steps"), mean("gravity_pd_steer")
own = full - steps
print(json.dumps({
    "full_system_tick_ns": round(full, 1),
    "two_mujoco_steps_ns": round(steps, 1),
    "controller_own_work_ns": round(own, 1),
    "own_work_share_of_steps": round(own / steps, 4),
    "gravity_pd_steer_ns": round(steer, 1),
    "own_work_without_two_steers_share": round((own - 2 * steer) / steps, 4),
}, indent=1))
PY
