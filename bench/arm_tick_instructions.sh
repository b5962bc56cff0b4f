#!/usr/bin/env bash
# The MuJoCo arm's tick (issue 11) in instructions, counted by valgrind's callgrind, so that the
# machine's load does not change the figure: per tick of the Panda stack, the instructions inside
# MuJoCo's two steps (mj_step2 + mj_step1 of the physical system and of the estimator's model,
# inclusive) and all the others (the EaSC and the loop controller's own work). The difference
# between 12,000 and 2,000 ticks, divided by 10,000, so that set-up cancels.
# Usage: bash bench/arm_tick_instructions.sh     (needs valgrind; installs the MuJoCo packages)
set -euo pipefail
cd "$(dirname "$0")/.."
eval "$(bash scripts/setup-mujoco.sh)"
cargo build -q --release -p easc-mujoco --features mujoco --example arm_ticks
exe="${CARGO_TARGET_DIR:-target}/release/examples/arm_ticks"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
count() { # ticks -> "total mujoco law"
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.$1" "$exe" "$1" >/dev/null 2>&1
    total=$(callgrind_annotate "$tmp/cg.$1" 2>/dev/null | sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' | tr -d ,)
    mj=$(callgrind_annotate --inclusive=yes --threshold=100 "$tmp/cg.$1" 2>/dev/null |
        awk '/ mj_step1 | mj_step2 |:mj_step1 |:mj_step2 / {gsub(",", "", $1); s += $1} END {print s + 0}')
    # the PD law's steer and E_kin (its rigid-body terms; the steer of the loop controller and
    # of its model in the estimator), inclusive
    law=$(callgrind_annotate --inclusive=yes --threshold=100 "$tmp/cg.$1" 2>/dev/null |
        awk '/GravityPd<_> as easc_core::control::law::ControlLaw<_>>::(steer|kinetic_energy) / {gsub(",", "", $1); s += $1} END {print s + 0}')
    echo "$total $mj $law"
}
read -r ta ma la < <(count 2000)
read -r tb mb lb < <(count 12000)
python3 - "$ta" "$ma" "$la" "$tb" "$mb" "$lb" <<'PY'
import json, sys
ta, ma, la, tb, mb, lb = map(int, sys.argv[1:])
total, mujoco, law = (tb - ta) / 10000, (mb - ma) / 10000, (lb - la) / 10000
print(json.dumps({
    "instructions_per_tick": round(total),
    "in_two_mujoco_steps": round(mujoco),
    "controller_own_work": round(total - mujoco),
    "own_work_share_of_steps": round((total - mujoco) / mujoco, 4),
    "of_which_pd_law_steer_and_e_kin": round(law),
    "rest_core_layers_share_of_steps": round((total - mujoco - law) / mujoco, 4),
}, indent=1))
PY
