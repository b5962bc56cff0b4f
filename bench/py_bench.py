#!/usr/bin/env python3
"""Benchmarks of the Python API (easc installed with `pip install .`).

Measures, and prints as JSON:

* ``controller_step_ns`` -- one ``Controller.step(x)`` call from a Python loop (the stepping API
  for a plant or driver written in Python; target <= 2000 ns), median over repeats, with the
  cost of the bare Python loop (``loop_ns``) reported separately and not subtracted;
* ``system_run_ns_per_tick`` -- ``System.run()`` per tick: the tick in Rust plus building
  the NumPy columns (for comparison);
* ``system_step_ns`` -- one ``System.step()`` returning a ``TickRecord``;
* ``sweep_*`` -- a friction sweep (real friction uniform in 0.5-5 Ns/m, the paper's friction
  scenario) through ``easc.sweep``: scenario-ticks per second end to end (set-up included) and
  inside the batch kernel only, for the batch kernel and for the full ``System`` per scenario.

Usage: python bench/py_bench.py [--quick] [--scenarios N] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

import easc


def _median_ns_per_call(fn, calls: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(calls)
        times.append((time.perf_counter_ns() - t0) / calls)
    return statistics.median(times)


def bench_controller(calls: int, repeats: int) -> dict:
    cfg = easc.ScenarioConfig.paper("ideal").replace(duration=1e6)  # never runs out of ticks

    def loop(n):
        x = 0.0
        for _ in range(n):
            x = x + 0.0

    def step(n):
        ctl = easc.Controller(cfg)
        s = ctl.step
        x = 0.0
        for _ in range(n):
            s(x)

    def step_with_plant(n):
        ctl = easc.Controller(cfg)
        s = ctl.step
        x, v, T = 0.0, 0.0, 1e-3
        for _ in range(n):
            f = s(x)
            x += T * v + 0.5 * T * T * f
            v += T * f

    return {
        "loop_ns": _median_ns_per_call(loop, calls, repeats),
        "controller_step_ns": _median_ns_per_call(step, calls, repeats),
        "controller_step_with_python_plant_ns": _median_ns_per_call(step_with_plant, calls, repeats),
    }


def bench_system(calls: int, repeats: int) -> dict:
    cfg = easc.ScenarioConfig.paper("ideal").replace(duration=1e6)

    def step(n):
        sys_ = easc.System(cfg)
        s = sys_.step
        for _ in range(n):
            s()

    rust = []
    for _ in range(repeats):
        c = easc.ScenarioConfig.paper("ideal").replace(duration=calls * 1e-3)
        sys_ = easc.System(c)
        t0 = time.perf_counter_ns()
        sys_.run()
        rust.append((time.perf_counter_ns() - t0) / sys_.total_ticks)
    return {
        "system_step_ns": _median_ns_per_call(step, calls, repeats),
        "system_run_ns_per_tick": statistics.median(rust),
    }


def bench_sweep(scenarios: int, repeats: int) -> dict:
    base = easc.ScenarioConfig.paper("friction")
    b = np.random.default_rng(0).uniform(0.5, 5.0, scenarios)
    out: dict = {"sweep_scenarios": scenarios, "sweep_ticks_per_scenario": base.ticks}
    for method in ("batch", "system"):
        n = scenarios if method == "batch" else max(scenarios // 10, 100)
        best_e2e, best_kernel, threads = 0.0, 0.0, 0
        for _ in range(repeats):
            r = easc.sweep(base, {"plant_damping": b[:n]}, method=method, progress=False)
            best_e2e = max(best_e2e, r.meta["scenario_ticks_per_s"])
            if method == "batch":
                # kernel_s is summed over worker threads: per-core kernel throughput
                best_kernel = max(best_kernel, r.meta["ticks_total"] / r.meta["kernel_s"])
            threads = r.meta["threads"]
        out[f"sweep_{method}_scenarios"] = n
        out[f"sweep_{method}_scenario_ticks_per_s"] = best_e2e
        if method == "batch":
            # ticks / kernel time summed over the worker threads: the kernel's rate per core
            out["sweep_batch_kernel_scenario_ticks_per_s_per_core"] = best_kernel
        out["sweep_threads"] = threads
    # the same sweep in vectorised NumPy (easc.testing.lockstep_reference: one NumPy pass per
    # tick over all scenarios, one core) as the baseline the issue compares against
    from easc.testing import lockstep_reference

    n = min(scenarios, 10_000)
    best = 0.0
    for _ in range(max(1, repeats // 2)):
        t0 = time.perf_counter()
        lockstep_reference(base, plant_damping=b[:n])
        best = max(best, n * base.ticks / (time.perf_counter() - t0))
    out["numpy_reference_scenarios"] = n
    out["numpy_reference_scenario_ticks_per_s"] = best
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few calls (a smoke run for CI)")
    ap.add_argument("--scenarios", type=int, default=20_000)
    ap.add_argument("--out", help="also write the JSON here")
    a = ap.parse_args(argv)
    calls, repeats = (20_000, 3) if a.quick else (200_000, 7)
    scen = min(a.scenarios, 2_000) if a.quick else a.scenarios
    res = {
        "easc": easc.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cores": os.cpu_count(),
        "calls": calls,
        "repeats": repeats,
    }
    res.update(bench_controller(calls, repeats))
    res.update(bench_system(calls, repeats))
    res.update(bench_sweep(scen, max(3, repeats // 2)))
    text = json.dumps(res, indent=2)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
