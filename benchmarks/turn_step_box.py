#!/usr/bin/env python3
"""Max push inside a 90-degree turn (radius 1 m) with the NMPC's delta u box in the landing foot's axes
(default) and in the stance foot's axes (``step_box_in_stance_axes = true``, the ablation); push in the
middle step, 0.05 s, forward / left / right of the stance heading, t = 0 and 0.3 s, 10 N grid.

Usage: python benchmarks/turn_step_box.py OUT.json   (prints one line per point; about 4 min)
"""
import sys
import json
import math
import time

from dcmpc import footsteps
from dcmpc.experiments.max_push import max_push
steps = footsteps.turn_steps(math.pi / 2, 1.0)
k = 2 * (len(steps) // 4)
heading = steps[k - 1]["yaw"]
print("steps", len(steps), "push step", k, "support heading", heading, "landing heading", steps[k]["yaw"] if k < len(steps) else None, flush=True)
dirs = {"forward": 0.0, "left": math.pi / 2, "right": -math.pi / 2}
out = {}
t0 = time.time()
for variant in ("landing", "stance"):
    for t in (0.0, 0.3):
        for name, a in dirs.items():
            d = (math.cos(heading + a), math.sin(heading + a))
            r = max_push({"gait": {"steps": steps}, "controller": {"type": "nmpc", "step_box_in_stance_axes": variant == "stance"},
                          "push": {"step": k, "time": t, "duration": 0.05}}, direction=d, resolution=10.0)
            out[f"{variant} {name} t={t}"] = r["max_force_N"]
            print(variant, name, t, r["max_force_N"], f"{time.time()-t0:.0f}s", flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
