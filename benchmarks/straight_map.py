#!/usr/bin/env python3
"""The 21-point max-push map of the straight default walk (nmpc consistent; forward, +y, -y;
push at t = 0.0..0.6 s into the 2nd step, 0.05 s, 10 N grid) -- the reproduce's map settings.

Usage: python benchmarks/straight_map.py OUT.json [--controller JSON] [--simulation JSON] [--predictive-prepare]
[--times T ...] [--directions D ...] (prints one line per point; about 2-4 min for the whole map). ``--controller`` merges
[controller] keys into ``{"type": "nmpc"}``, e.g. ``'{"terminal_capture": true}'`` or
``'{"preset": "flat-foot-tuned"}'`` (``'{"type": "baseline"}'`` replaces the type); ``--simulation`` gives
[simulation] keys, e.g. ``'{"retimed_reference": true}'``; ``--predictive-prepare`` is ``controller.predictive_prepare = true``.
"""
import argparse
import json
import time

from dcmpc.experiments.max_push import max_push

DIRECTIONS = {"forward": (1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("out")
ap.add_argument("--controller", default="{}", help="JSON object of [controller] keys merged into type = nmpc")
ap.add_argument("--simulation", default="{}", help="JSON object of [simulation] keys")
ap.add_argument("--predictive-prepare", action="store_true", help="with controller.predictive_prepare = true")
ap.add_argument("--times", nargs="+", type=float, default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
ap.add_argument("--directions", nargs="+", choices=tuple(DIRECTIONS), default=list(DIRECTIONS))
args = ap.parse_args()
controller = {"type": "nmpc", **json.loads(args.controller)}
simulation = json.loads(args.simulation)
if args.predictive_prepare:
    controller["predictive_prepare"] = True
out = {}
t0 = time.time()
for name in args.directions:
    d = DIRECTIONS[name]
    for t in args.times:
        scenario = {"controller": dict(controller), "push": {"step": 2, "time": t, "duration": 0.05}}
        if simulation:
            scenario["simulation"] = dict(simulation)
        r = max_push(scenario,
                     direction=d, resolution=10.0)
        out[f"{name} t={t}"] = r["max_force_N"]
        print(name, t, r["max_force_N"], f"{time.time()-t0:.0f}s", flush=True)
with open(args.out, "w") as f:
    json.dump(out, f, indent=1)
