#!/usr/bin/env python3
"""Sweep the adaptation envelope: does E_tank stay >= -1 % of the budget, and is the goal reached?

Runs the real `easc` binary (`easc run <model>`) on one generated model file per grid point and
reads the result back from each run's summary.json. The plant is the paper's use case (a PID-driven
cart, budget = preview of the nominal plan) varied along the axes of the envelope:

* profile: every profile of the model language (`linear`, `minimum_jerk`: a plan that brakes to
  rest), `--profiles` to choose;
* speed v: the plan moves v*1 s in 1 s, v in 0.3 .. 3 m/s;
* friction ratio rho: the real damping is rho times the model's 1 N*s/m, rho in 1 .. 10;
* mass m: 0.2 .. 20 kg (robot model, plant and kinetic mass; the PID gains are the paper's per kg:
  kp = 400 m, ki = 1000 m, kd = 40 m, so that the loop is tuned to its robot);
* loop period T: 0.1 .. 10 ms;
* sequence divider d: 1 or 10 loop periods per sequence period (sequence rate down to 1/10);
* dimension N: 1, plus the worst corners again in 3 DOF (goal v*1 s along every axis).

Writes a CSV table, a Markdown table (one row per point) and a PNG figure (min E_tank / budget per
point, one marker per policy and profile). Usage:

    python3 bench/adapt_envelope.py --policy tank_servo guaranteed --levels full \
        --out docs/img/adapt_envelope

`--levels corners` runs only the 2-level corners, `--levels reduced` a handful of worst corners
(what the test runs), `--levels random` `--samples` points drawn inside the envelope (log-uniform
in v, rho, m and T, d uniform in 1..10, 1 DOF; `--seed` fixes them). `EASC_BIN` or `--easc` names the binary (default: $CARGO_TARGET_DIR/release/easc).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LEVELS = {
    "speed": [0.3, 1.0, 3.0],
    "friction": [1.0, 3.0, 10.0],
    "mass": [0.2, 1.0, 20.0],
    "period_ms": [0.1, 1.0, 10.0],
    "divider": [1, 10],
}

# the model language's trajectory profiles (easc_core::sequence::Profile)
PROFILES = ["linear", "minimum_jerk"]

POLICIES = {
    # the paper's tank servo (examples/paper-adapted.yaml)
    "tank_servo": "{ policy: tank_servo, band: 50 mJ, floor: 0 J, min_rate: 0.05, slew: 20 1/s }",
    # the guaranteed law with its defaults
    "guaranteed": "{ policy: guaranteed, floor: 0 J, min_rate: 0.05 }",
    "none": "none",
}

TEMPLATE = """easc: 1
name: envelope
dimension: {n}
causality: force_position
rates: {{ loop: {period} s, sequence: {seq} s }}
duration: {duration} s
components:
  easc:
    kind: easc
    contains:
      planner:
        kind: setpoint_computing
        params:
          start: 0 m
          waypoints: [{{ goal: {goal} m, duration: 1 s }}]
          profile: {profile}
          goal_tolerance: 1 cm
          adaptation: {adaptation}
      estimator:
        kind: energy_estimator
        params: {{ budget: preview }}
        contains:
          lc_model: {{ kind: lc_model, params: {{ kp: {kp}, ki: {ki}, kd: {kd} }} }}
          robot_model: {{ kind: robot_model, params: {{ mass: {mass} kg, damping: 1 N*s/m }} }}
          budget_sampling: {{ kind: energy_sampling }}
  lc:
    kind: loop_controller
    params: {{ kinetic_mass: {mass} kg }}
    contains:
      pid: {{ kind: control_law, params: {{ kp: {kp}, ki: {ki}, kd: {kd} }} }}
      observer:
        kind: energy_observer
        contains:
          ex_sampling: {{ kind: energy_sampling }}
          tank: {{ kind: energy_tank, params: {{ initial: 0 J }} }}
  cart:
    kind: plant
    params: {{ mass: {mass} kg, damping: {damping} N*s/m }}
connections:
  - planner.sp -> lc_model.sp
  - planner.sp -> pid.sp
  - lc_model.st -> budget_sampling.st_in
  - budget_sampling.st_out -> robot_model.st
  - robot_model.fb -> budget_sampling.fb_in
  - budget_sampling.fb_out -> lc_model.fb
  - budget_sampling.dh -> tank.dh_budget
  - pid.st -> ex_sampling.st_in
  - ex_sampling.st_out -> cart.st
  - cart.fb -> ex_sampling.fb_in
  - ex_sampling.fb_out -> pid.fb
  - ex_sampling.dh -> tank.dh_ex
  - pid.fb_rbt -> planner.fb_rbt
  - pid.fb_lc -> planner.fb_lc
  - pid.e_kin -> planner.e_kin
  - pid.e_pot -> planner.e_pot
  - tank.e_tank -> planner.e_tank
"""


def model_text(policy: str, speed, friction, mass, period_ms, divider, n=1,
               profile: str = "linear") -> str:
    if profile not in PROFILES:
        raise SystemExit(f"--profiles: unknown profile {profile!r} ({', '.join(PROFILES)})")
    period = period_ms * 1e-3
    # long enough to reach the goal at the slowest rate the friction calls for
    duration = 3.0 + 1.5 * friction
    return TEMPLATE.format(
        n=n,
        period=f"{period:.6g}",
        seq=f"{period * divider:.6g}",
        duration=f"{duration:.6g}",
        goal=f"{speed:.6g}",
        adaptation=POLICIES[policy],
        profile=profile,
        kp=f"{400 * mass:.6g} N/m",
        ki=f"{1000 * mass:.6g} N/(m*s)",
        kd=f"{40 * mass:.6g} N*s/m",
        mass=f"{mass:.6g}",
        damping=f"{friction:.6g}",
    )


def random_points(samples: int, seed: int):
    """`samples` points inside the envelope, log-uniform in each range, from `seed`."""
    rng = random.Random(seed)

    def log_uniform(lo, hi):
        return math.exp(rng.uniform(math.log(lo), math.log(hi)))

    return [
        (round(log_uniform(0.3, 3.0), 4), round(log_uniform(1.0, 10.0), 4),
         round(log_uniform(0.2, 20.0), 4), round(log_uniform(0.1, 10.0), 4),
         rng.randint(1, 10), 1)
        for _ in range(samples)
    ]


def grid(levels: str, samples: int = 100, seed: int = 1):
    """The grid points (speed, friction, mass, period_ms, divider, n)."""
    if levels == "random":
        return random_points(samples, seed)
    if levels == "full":
        axes = [LEVELS[k] for k in ("speed", "friction", "mass", "period_ms", "divider")]
        pts = [p + (1,) for p in itertools.product(*axes)]
    elif levels == "corners":
        axes = [
            [LEVELS[k][0], LEVELS[k][-1]]
            for k in ("speed", "friction", "mass", "period_ms", "divider")
        ]
        pts = [p + (1,) for p in itertools.product(*axes)] + [(1.0, 3.0, 1.0, 1.0, 1, 1)]
    elif levels == "reduced":
        pts = [
            (3.0, 10.0, 20.0, 10.0, 10, 1),
            (3.0, 10.0, 0.2, 0.1, 10, 1),
            (3.0, 3.0, 1.0, 1.0, 10, 1),
            (1.0, 3.0, 1.0, 1.0, 1, 1),
            # a heavy cart on a minimum-jerk plan: the law raced the rate up while it braked
            (1.0, 6.0, 10.0, 1.0, 1, 1),
        ]
    else:
        raise SystemExit(f"--levels: unknown level set {levels!r} (full, corners, reduced, random)")
    if levels != "reduced":
        # the worst corners again in 3 DOF
        pts += [(3.0, 10.0, m, t, 10, 3) for m in (0.2, 20.0) for t in (0.1, 10.0)]
    return pts


def run_point(easc: str, policy: str, profile: str, point, work: Path) -> dict:
    speed, friction, mass, period_ms, divider, n = point
    tag = f"{policy}-{profile}-v{speed}-r{friction}-m{mass}-T{period_ms}-d{divider}-n{n}"
    d = work / tag
    d.mkdir()
    model = d / "model.yaml"
    model.write_text(model_text(policy, speed, friction, mass, period_ms, divider, n, profile))
    out = d / "out"
    p = subprocess.run(
        [easc, "run", str(model), "-o", str(out)], capture_output=True, text=True, timeout=600
    )
    if p.returncode != 0:
        raise SystemExit(f"easc run failed for {tag} (exit {p.returncode}): {p.stderr.strip()}")
    fig = json.loads((out / "summary.json").read_text())["figures"]
    shutil.rmtree(d)
    budget = fig["preview_budget_J"]
    e_min = min(fig["e_tank_min_window_J"], fig["e_tank_min_after_J"])
    reached = fig["goal_reached_s"]
    return {
        "policy": policy,
        "profile": profile,
        "speed_mps": speed,
        "friction_ratio": friction,
        "mass_kg": mass,
        "period_ms": period_ms,
        "divider": divider,
        "dof": n,
        "budget_J": budget,
        "e_tank_min_J": e_min,
        "e_tank_min_share": e_min / budget,
        "goal_reached_s": reached if reached is not None else float("nan"),
        "holds": bool(e_min >= -0.01 * budget and reached is not None),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", nargs="+", default=["tank_servo", "guaranteed"],
                    choices=sorted(POLICIES))
    ap.add_argument("--profiles", nargs="+", default=list(PROFILES), choices=PROFILES,
                    help="trajectory profiles to sample (default: all)")
    ap.add_argument("--levels", default="full", choices=["full", "corners", "reduced", "random"])
    ap.add_argument("--samples", type=int, default=100, help="points of --levels random")
    ap.add_argument("--seed", type=int, default=1, help="seed of --levels random")
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "adapt_envelope"),
                    help="output stem: writes <stem>.csv, <stem>.md and <stem>.png")
    ap.add_argument("--easc", default=None, help="the easc binary")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--model-text", nargs=7, metavar=("POLICY", "V", "RHO", "M", "T_MS", "D", "N"),
                    help="print the model of one grid point and exit (the one writer of the "
                         "sweep's models: crates/easc-cli/tests/adapt_envelope.rs uses it); its "
                         "profile is the first of --profiles")
    a = ap.parse_args(argv)
    if a.model_text:
        pol, v, rho, m, t_ms, d, n = a.model_text
        if pol not in POLICIES:
            raise SystemExit(f"--model-text: unknown policy {pol!r} ({', '.join(sorted(POLICIES))})")
        sys.stdout.write(model_text(pol, float(v), float(rho), float(m), float(t_ms), int(d), int(n),
                                    a.profiles[0]))
        return 0
    easc = a.easc or os.environ.get("EASC_BIN") or str(
        Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "easc"
    )
    if not Path(easc).exists():
        raise SystemExit(f"--easc: no easc binary at {easc} (cargo build --release -p easc-cli)")
    if a.samples < 1:
        raise SystemExit(f"--samples: {a.samples} is not a count of points >= 1")
    pts = grid(a.levels, a.samples, a.seed)
    jobs = [(pol, prof, p) for pol in a.policy for prof in a.profiles for p in pts]
    with tempfile.TemporaryDirectory(prefix="adapt_envelope_") as tmp:
        with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
            rows = list(ex.map(lambda j: run_point(easc, j[0], j[1], j[2], Path(tmp)), jobs))
    stem = Path(a.out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    with open(stem.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    write_markdown(rows, stem.with_suffix(".md"))
    if not a.no_figure:
        write_figure(rows, stem.with_suffix(".png"))
    for pol in a.policy:
        for prof in a.profiles:
            mine = [r for r in rows if r["policy"] == pol and r["profile"] == prof]
            worst = min(mine, key=lambda r: r["e_tank_min_share"])
            never = sum(r["goal_reached_s"] != r["goal_reached_s"] for r in mine)
            print(
                f"{pol} {prof}: {sum(r['holds'] for r in mine)}/{len(mine)} points hold; "
                f"goal never reached at {never}; worst min E_tank = "
                f"{100 * worst['e_tank_min_share']:.2f} % of the budget at v={worst['speed_mps']} "
                f"rho={worst['friction_ratio']} m={worst['mass_kg']} T={worst['period_ms']} ms "
                f"d={worst['divider']} N={worst['dof']}"
            )
    return 0


def write_markdown(rows, path: Path) -> None:
    head = ("policy", "profile", "v [m/s]", "rho", "m [kg]", "T [ms]", "d", "N", "budget [J]",
            "min E_tank [% budget]", "goal reached [s]", "holds")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(
            f"| {r['policy']} | {r['profile']} | {r['speed_mps']:g} | {r['friction_ratio']:g} | {r['mass_kg']:g} | "
            f"{r['period_ms']:g} | {r['divider']} | {r['dof']} | {r['budget_J']:.4g} | "
            f"{100 * r['e_tank_min_share']:.2f} | {r['goal_reached_s']:.3g} | "
            f"{'yes' if r['holds'] else '**no**'} |"
        )
    path.write_text("\n".join(lines) + "\n")


def write_figure(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pols = sorted({r["policy"] for r in rows})
    profs = [p for p in PROFILES if any(r["profile"] == p for r in rows)]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    marks = {"tank_servo": "x", "guaranteed": "o", "none": "+"}
    colors = {"linear": "C0", "minimum_jerk": "C1"}
    for pol in pols:
        for prof in profs:
            mine = [r for r in rows if r["policy"] == pol and r["profile"] == prof]
            xs = range(len(mine))
            style = dict(ms=4, fillstyle="none", color=colors.get(prof), label=f"{pol}, {prof}")
            ax.plot(xs, [100 * r["e_tank_min_share"] for r in mine], marks.get(pol, "."), **style)
            bx.plot(xs, [r["goal_reached_s"] for r in mine], marks.get(pol, "."), **style)
    ax.axhline(-1.0, color="r", lw=1, label="-1 % of the budget")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("min E_tank [% of budget]")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("adaptation envelope: " + " and ".join(profs) + " profiles, v 0.3-3 m/s, "
                 "friction 1-10x,\nm 0.2-20 kg, T 0.1-10 ms, d 1/10, N 1/3")
    bx.set_ylabel("goal reached [s]")
    bx.set_xlabel("grid point (order of the table within each policy and profile)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
