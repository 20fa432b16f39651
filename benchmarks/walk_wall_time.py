#!/usr/bin/env python3
"""Wall time of one simulated walk (not a test: it writes numbers to a file and asserts nothing).

Runs the default 7.7 s walk (8 steps, 200 N x 0.05 s forward push at step 2) with the ``ankle``
controller N times after a warm-up and reports, for the C++ loop (``WalkingSimulation.run``) and
for the whole ``dcmpc.simulate`` call (validation, preview-gain Riccati solve, run, log copy):
median, min, max and inter-quartile range of the wall time, and the real-time factor
(simulated time / wall time).

Machine reference, measured in the same run: the same number of ticks of the plant alone (exact
LIPM step of both axes with math.cosh/sinh) in a plain Python loop. The ratio walk / reference
says how many "Python plant walks" the C++ closed loop costs, which varies less between machines
than seconds do.

Target: median C++ walk under 0.2 s, i.e. more than 35x real time.

Usage: python benchmarks/walk_wall_time.py [--repeats 20] [--warmup 3] [--out PATH]
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

import dcmpc
from dcmpc.atomic import write_json

TARGET_WALL_TIME_S = 0.2
TARGET_REAL_TIME_FACTOR = 35.0
DEFAULT_OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "walk_wall_time.json")


def stats(samples):
    """Median, spread and all samples of a list of wall times [s]."""
    q1, _, q3 = statistics.quantiles(samples, n=4) if len(samples) > 1 else (samples[0],) * 3
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples), "q1": q1, "q3": q3,
            "samples": samples}


def python_plant_walk(ticks, tick, omega):
    """Reference workload: ``ticks`` exact LIPM steps of two axes in plain Python; returns wall time [s]."""
    ch, sh = math.cosh(omega * tick), math.sinh(omega * tick)
    x = [0.0, 0.0]
    v = [0.0, 0.0]
    cmp_ = [0.01, -0.01]
    start = time.perf_counter()
    for _ in range(ticks):
        for a in range(2):
            d = x[a] - cmp_[a]
            x[a], v[a] = cmp_[a] + d * ch + v[a] / omega * sh, omega * d * sh + v[a] * ch
    return time.perf_counter() - start


def git_commit():
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=os.path.dirname(os.path.abspath(__file__)),
                              capture_output=True, text=True, timeout=5).stdout.strip() or None
    except OSError:
        return None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed walks (default: %(default)s)")
    parser.add_argument("--warmup", type=int, default=3, help="untimed walks first (default: %(default)s)")
    parser.add_argument("--controller", default="ankle", help="controller type (default: %(default)s)")
    parser.add_argument("--out", default=DEFAULT_OUT, help="JSON output (default: benchmarks/results/...)")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.warmup < 0:
        parser.error("--repeats must be >= 1 and --warmup >= 0")

    scenario = dcmpc.load_scenario(None, {"controller.type": args.controller})
    for _ in range(args.warmup):
        dcmpc.simulate(scenario)
    run_s, call_s = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        result = dcmpc.simulate(scenario)
        call_s.append(time.perf_counter() - start)
        run_s.append(result.wall_time_s)
    summary = result.summary()
    ticks = summary["ticks"]
    tick = scenario.simulation["tick"]
    simulated = ticks * tick
    omega = math.sqrt(scenario.robot["gravity"] / scenario.robot["com_height"])
    reference_s = [python_plant_walk(ticks, tick, omega) for _ in range(max(5, args.repeats // 2))]

    run, call, ref = stats(run_s), stats(call_s), stats(reference_s)
    rtf = simulated / run["median"]
    meets = run["median"] < TARGET_WALL_TIME_S and rtf > TARGET_REAL_TIME_FACTOR
    report = {
        "benchmark": "walk_wall_time",
        "what": f"default walk, controller '{args.controller}', {args.repeats} timed runs after {args.warmup} warm-up",
        "recovered": summary["recovered"],
        "ticks": ticks,
        "simulated_time_s": simulated,
        "cpp_run_s": run,
        "simulate_call_s": call,
        "real_time_factor": {"median": rtf, "min": simulated / run["max"], "max": simulated / run["min"]},
        "reference": {"what": "plain-Python loop of the plant alone: exact LIPM step of 2 axes per tick, same ticks",
                      "wall_time_s": ref},
        "ratio_cpp_walk_to_reference": run["median"] / ref["median"],
        "target": {"cpp_run_median_s_below": TARGET_WALL_TIME_S, "real_time_factor_above": TARGET_REAL_TIME_FACTOR},
        "meets_target": meets,
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpu_count": os.cpu_count(), "python": sys.version.split()[0], "numpy": np.__version__},
        "dcmpc_version": dcmpc.__version__,
        "git_commit": git_commit(),
        "timestamp_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "scenario": scenario.to_dict(),
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    write_json(args.out, report)

    ms = lambda s: f"{1000 * s:.1f} ms"  # noqa: E731
    print(f"walk: {simulated:.2f} s simulated, {ticks} ticks, controller '{args.controller}', "
          f"{'recovered' if summary['recovered'] else 'NOT recovered'}")
    print(f"C++ run      median {ms(run['median'])}  (min {ms(run['min'])}, max {ms(run['max'])}, "
          f"IQR {ms(run['q1'])}-{ms(run['q3'])})  -> {rtf:.0f}x real time")
    print(f"simulate()   median {ms(call['median'])}  (min {ms(call['min'])}, max {ms(call['max'])})")
    print(f"reference    median {ms(ref['median'])}  (Python plant-only loop)  -> ratio C++ walk / reference "
          f"{report['ratio_cpp_walk_to_reference']:.2f}")
    print(f"target: C++ walk < {TARGET_WALL_TIME_S} s (> {TARGET_REAL_TIME_FACTOR:.0f}x real time): "
          f"{'met' if meets else 'NOT met'}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
