"""Per-tick NMPC solve time over the default pushed walk, at several horizons (a benchmark, not a test).

Runs the default walk (8 steps, 0.15 m, 0.7 s) with a forward push (default 200 N, 0.05 s, start of
the 2nd step) under the `nmpc` controller for each horizon and variant, several times, and reports
the distribution of the per-tick controller wall time (median, p90, p99, max in microseconds), SQP
and QP iterations, and the ratio of each median against the `ankle` controller's per-tick time in
the same run (a reference measured on the same machine at the same moment). Writes JSON.

    python benchmarks/nmpc_solve_time.py [--horizons 10 15 20] [--variants consistent reference]
                                          [--repeats 3] [--force 200] [--out benchmarks/results/nmpc_solve_time.json]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from dcmpc import _core


def run_walk(controller, force, settings=None):
    robot = _core.RobotParameters()
    gait = _core.GaitParameters()
    push = _core.PushParameters()
    push.force = np.array([force, 0.0])
    sim = _core.WalkingSimulation(robot, gait, [push], settings or _core.LoopSettings(), controller)
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    log, ch = sim.log(), sim.channels()
    return {name: log[:, ch.index(name)] for name in ("solve_time_us", "sqp_iterations", "qp_iterations", "status")}, \
        sim.summary(), wall


def nmpc(horizon, variant):
    robot = _core.RobotParameters()
    if variant == "reference":
        p = _core.NmpcParameters.reference_defaults()
        p.variant = _core.NmpcVariant.reference
    else:
        p = _core.NmpcParameters()
    p.horizon = horizon
    p.omega = robot.omega()
    settings = _core.LoopSettings()
    if variant == "reference":
        settings.carry_step_change_over_touchdown = True
        settings.integrator_scale = 1.0
    return _core.NmpcController(p), settings


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--horizons", type=int, nargs="+", default=[10, 15, 20])
    ap.add_argument("--variants", nargs="+", default=["consistent"], choices=["consistent", "reference"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--force", type=float, default=200.0)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "nmpc_solve_time.json"))
    args = ap.parse_args()

    a = _core.AnkleParameters()
    a.omega = _core.RobotParameters().omega()
    ankle_times = []
    for _ in range(args.repeats):
        sig, _, _ = run_walk(_core.AnkleController(a), args.force)
        ankle_times.append(float(np.median(sig["solve_time_us"])))
    ankle_median = float(np.median(ankle_times))

    rows = []
    for variant in args.variants:
        for H in args.horizons:
            medians, all_t, sqp, qp, walls, recovered = [], [], [], [], [], []
            for _ in range(args.repeats):
                ctl, settings = nmpc(H, variant)
                sig, summ, wall = run_walk(ctl, args.force, settings)
                t = sig["solve_time_us"]
                medians.append(float(np.median(t)))
                all_t.append(t)
                sqp.append(int(sig["sqp_iterations"].max()))
                qp.append(float(np.median(sig["qp_iterations"])))
                walls.append(wall)
                recovered.append(bool(summ["recovered"]))
            t = np.concatenate(all_t)
            row = {
                "variant": variant, "horizon": H, "ticks": int(t.size),
                "median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
                "p99_us": float(np.percentile(t, 99)), "max_us": float(t.max()),
                "median_us_per_repeat": medians, "median_spread_us": float(max(medians) - min(medians)),
                "sqp_iterations_max": max(sqp), "qp_iterations_median": float(np.median(qp)),
                "walk_wall_time_s_median": float(np.median(walls)), "recovered": recovered,
                "ratio_to_ankle_median": float(np.median(t)) / ankle_median,
            }
            rows.append(row)
            print(f"{variant:10s} H={H:2d}: median {row['median_us']:7.1f} us  p90 {row['p90_us']:7.1f}  "
                  f"p99 {row['p99_us']:7.1f}  max {row['max_us']:8.1f}  (x{row['ratio_to_ankle_median']:.0f} ankle; "
                  f"spread of medians {row['median_spread_us']:.1f} us, SQP <= {row['sqp_iterations_max']})")
    out = {"push_force_N": args.force, "repeats": args.repeats, "ankle_median_us": ankle_median,
           "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
           "rows": rows}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
    os.replace(tmp, args.out)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
