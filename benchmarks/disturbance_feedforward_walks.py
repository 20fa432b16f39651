#!/usr/bin/env python3
"""The disturbance feedforward (``disturbance_stages`` K) off and on outside the straight walk's map:
max push (10 N grid, 0.05 s) for each K given

* inside a 90-degree turn of radius 1 m (dcmpc.footsteps.turn_steps, the push in the middle step,
  forward / left / right of the support foot's heading at t = 0 and 0.3 s; as benchmarks/turn_step_box.py);
* in the continuous walk (gait.walk_velocity = 0.3 m/s, 0, 0.2 rad/s, 20 s): the push at step 8
  (push.at = 0.7 (8 + 1) s + t, as benchmarks/walking_results.py), forward / left / right of the walk's
  heading there (0.2 rad/s x 0.7 s x 8) at t = 0 and 0.3 s into the step;
* with the point-foot preset (stride 0.1 m, 0.6 s phases: the reproduce's Fig. 6 walk), +x at the 2nd
  step, t = 0, 0.2, 0.4 s.

Usage: python benchmarks/disturbance_feedforward_walks.py OUT.json [K[:TAU] ...] [--point-foot-only]
(default K = 0 1; K:TAU also sets disturbance_filter_time = TAU [s]; prints one line per point; about
6 min per K on the loaded 2 cores, the point-foot part about 30 s)
"""
import json
import math
import sys
import time

from dcmpc import footsteps
from dcmpc.experiments.max_push import max_push

POINT_FOOT_ONLY = "--point-foot-only" in sys.argv
Ks = [a for a in sys.argv[2:] if not a.startswith("--")] or ["0", "1"]
TIMES = (0.0, 0.3)
DIRS = {"forward": 0.0, "left": math.pi / 2, "right": -math.pi / 2}
steps = footsteps.turn_steps(math.pi / 2, 1.0)
k_turn = 2 * (len(steps) // 4)
turn_heading = steps[k_turn - 1]["yaw"]
# the continuous walk: step 8 at 0.7 s per step (no double support); heading at that step: yaw rate x time
WALK = {"walk_velocity": [0.3, 0.0, 0.2], "walk_duration": 20.0}
K_WALK = 8
out = {"turn_push_step": k_turn, "turn_support_heading_rad": turn_heading, "points": {}}
t0 = time.time()


def record(name, r):
    out["points"][name] = r["max_force_N"]
    print(name, r["max_force_N"], f"{time.time() - t0:.0f}s", flush=True)


for arg in Ks:
    K = arg
    k, _, tau = arg.partition(":")
    ctl = {"type": "nmpc", "disturbance_stages": int(k)}
    if tau:
        ctl["disturbance_filter_time"] = float(tau)
    for t in () if POINT_FOOT_ONLY else TIMES:
        for name, a in DIRS.items():
            d = (math.cos(turn_heading + a), math.sin(turn_heading + a))
            record(f"K={K} turn {name} t={t}",
                   max_push({"gait": {"steps": steps}, "controller": dict(ctl),
                             "push": {"step": k_turn, "time": t, "duration": 0.05}}, direction=d, resolution=10.0))
    for t in () if POINT_FOOT_ONLY else TIMES:
        for name, a in DIRS.items():
            heading = 0.2 * 0.7 * K_WALK  # the walk's heading at that step (as benchmarks/walking_results.py)
            d = (math.cos(heading + a), math.sin(heading + a))
            record(f"K={K} continuous {name} t={t}",
                   max_push({"gait": dict(WALK), "controller": dict(ctl),
                             "push": {"at": 0.7 * (K_WALK + 1) + t, "duration": 0.05}}, direction=d, resolution=10.0))
    for t in (0.0, 0.2, 0.4, 0.5):
        record(f"K={K} point-foot +x t={t}",
               max_push({"controller": {**ctl, "preset": "point-foot"}, "push": {"step": 2, "time": t, "duration": 0.05}},
                        {"gait.step_length": 0.1, "gait.step_duration": 0.6}, direction=(1.0, 0.0), resolution=10.0))
with open(sys.argv[1], "w") as f:
    json.dump(out, f, indent=1)
