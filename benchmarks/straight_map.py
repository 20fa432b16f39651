#!/usr/bin/env python3
"""The 21-point max-push map of the straight default walk (nmpc consistent; forward, +y, -y;
push at t = 0.0..0.6 s into the 2nd step, 0.05 s, 10 N grid) -- the reproduce's map settings.
Usage: python benchmarks/straight_map.py OUT.json [--predictive-prepare] (prints one line per point;
about 2-4 min; --predictive-prepare: with controller.predictive_prepare = true)."""
import json, sys, time
from dcmpc.experiments.max_push import max_push
out = {}
controller = {"type": "nmpc", **({"predictive_prepare": True} if "--predictive-prepare" in sys.argv[2:] else {})}
t0 = time.time()
for name, d in (("forward", (1.0, 0.0)), ("+y", (0.0, 1.0)), ("-y", (0.0, -1.0))):
    for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6):
        r = max_push({"controller": dict(controller), "push": {"step": 2, "time": t, "duration": 0.05}},
                     direction=d, resolution=10.0)
        out[f"{name} t={t}"] = r["max_force_N"]
        print(name, t, r["max_force_N"], f"{time.time()-t0:.0f}s", flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
