#!/usr/bin/env python3
"""Real-time factor of the whole-body loop of the humanoids (not a test: it writes numbers to a file and
asserts nothing).

Runs the default straight walk of each robot's nominal gait (8 steps, NMPC, unpushed) through
``dcmpc.fullbody.humanoid_walk.walk_humanoid`` (MuJoCo + Pinocchio + the torque QP + ProxQP, every
BLAS pool on one thread, as the walk always does) N times after one warm-up walk and reports, per
robot, median / min / max over the repeats of

* ``real_time_factor``: simulated time / wall time of the walk loop (the 0.5 s settling before the
  walk is not counted, as in the walk's summary);
* ``real_time_factor_cpu``: simulated time / CPU time of this process during the walk loop
  (``time.process_time``; the loop is single-threaded), i.e. the real-time factor on one core of its
  own, less dependent on what else the machine runs than the wall-time factor;
* ``mj_step_real_time_factor``: simulated time / the time spent in ``mujoco.mj_step`` in the same run,
  i.e. what a loop that did nothing but step the simulator would reach on this machine now;
* ``loop_to_mj_step_cost`` and ``qp_to_mj_step_cost``: wall time of the loop and of the torque QP
  (Pinocchio + assembly + ProxQP) over the ``mj_step`` time of the same run. These ratios depend
  less on the machine's load than the real-time factor does;
* the per-tick medians of the QP and ``mj_step`` times [us], and the walk's physics summary
  (foothold error, single-support ZMP error, max DCM error, failed QP ticks), so that a speed change
  can be checked not to change the walk.

The machine's load average is recorded before and after each robot.

Usage: python benchmarks/wholebody_rtf.py OUT.json [--robots g1 talos] [--repeats 3] [--steps 8] [--label TEXT]
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys

import numpy as np

PHYSICS = ("finished", "fell", "touchdowns", "foothold_error_rms_m", "foothold_error_max_m",
           "zmp_error_single_support_rms_m", "max_dcm_error_m", "qp_failures", "ticks")


def spread(samples):
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples), "samples": samples}


def one_walk(robot: str, steps: int):
    from dcmpc.fullbody.humanoid_walk import walk_humanoid

    r = walk_humanoid(robot, None, {"controller.type": "nmpc", "push.force": [0.0, 0.0],
                                    "gait.number_of_steps": steps})
    s = r.summary()
    qp_us, mj_us = r["qp_time_us"], r["mj_step_time_us"]
    sim_time = s["ticks"] * float(r.scenario.simulation["tick"])
    return {
        "real_time_factor": s["real_time_factor"],
        "real_time_factor_cpu": s["real_time_factor_cpu"],
        "mj_step_real_time_factor": sim_time / (1e-6 * float(np.sum(mj_us))),
        "loop_to_mj_step_cost": s["loop_to_mj_step_cost"],
        "qp_to_mj_step_cost": s["qp_to_mj_step_cost"],
        "qp_time_us_median": float(np.median(qp_us)),
        "mj_step_time_us_median": float(np.median(mj_us)),
        "physics": {k: s.get(k) for k in PHYSICS},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="JSON file to write")
    ap.add_argument("--robots", nargs="+", default=["g1", "talos"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=8, help="gait.number_of_steps (default 8, the nominal walk)")
    ap.add_argument("--label", default=None, help="a free-text label stored in the JSON (e.g. which version ran)")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be >= 1")
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or None
    except OSError:
        commit = None
    out = {"benchmark": "wholebody_rtf", "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(),
           "commit": commit, "label": a.label, "python": sys.version.split()[0], "machine": platform.machine(),
           "cpus": os.cpu_count(), "repeats": a.repeats, "steps": a.steps, "robots": {}}
    for robot in a.robots:
        load_before = os.getloadavg()
        one_walk(robot, 2)  # warm-up: imports, model loading, caches
        runs = [one_walk(robot, a.steps) for _ in range(a.repeats)]
        keys = [k for k in runs[0] if k != "physics"]
        res = {k: spread([r[k] for r in runs]) for k in keys}
        res["physics"] = [r["physics"] for r in runs]
        res["load_average_before"], res["load_average_after"] = list(load_before), list(os.getloadavg())
        out["robots"][robot] = res
        print(f"{robot}: real-time factor {res['real_time_factor']['median']:.2f} "
              f"[{res['real_time_factor']['min']:.2f}, {res['real_time_factor']['max']:.2f}], "
              f"on CPU time {res['real_time_factor_cpu']['median']:.2f}, mj_step only {res['mj_step_real_time_factor']['median']:.1f}, "
              f"loop/mj_step {res['loop_to_mj_step_cost']['median']:.1f}, "
              f"QP/mj_step {res['qp_to_mj_step_cost']['median']:.1f}, load {load_before[0]:.1f}", flush=True)
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
