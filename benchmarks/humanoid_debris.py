#!/usr/bin/env python3
"""Debris walks of a humanoid (not a test: it writes numbers to a file and asserts nothing).

Per seed, the default straight walk of the robot's nominal gait (8 steps, NMPC, unpushed) over
``--blocks`` seeded blocks of ``--height`` m on its path (``dcmpc.fullbody.debris``;
``walk_humanoid(robot, None, {...}, debris=Debris(N, seed, height))``), and reports per seed:
finished / fell (time, reason), max DCM error, the largest foot force (the foot force sensors: every
contact of a sole with the floor or a block), foothold error at touchdown and failed QP ticks; then
the count of finished walks. ``--flat-support`` walks with the
flat sole's contact points in the QP also on a block (``WalkGains(uneven_support=False)``), for the
comparison.

Usage: python benchmarks/humanoid_debris.py OUT.json [--robot g1] [--seeds 1-10] [--blocks 40]
       [--height 0.01] [--flat-support]
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import time


def _seeds(text: str):
    if "-" in text:
        a, b = text.split("-", 1)
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--robot", default="g1", choices=("g1", "talos"))
    ap.add_argument("--seeds", default="1-10", help="a range a-b or a list a,b,c (default 1-10)")
    ap.add_argument("--blocks", type=int, default=40)
    ap.add_argument("--height", type=float, default=0.01)
    ap.add_argument("--flat-support", action="store_true", help="the QP keeps the flat sole's points on blocks")
    args = ap.parse_args(argv)

    from dcmpc.fullbody.debris import Debris
    from dcmpc.fullbody.humanoid_walk import WalkGains, walk_humanoid

    gains = WalkGains(uneven_support=not args.flat_support)
    rows = []
    for seed in _seeds(args.seeds):
        t0 = time.perf_counter()
        r = walk_humanoid(args.robot, None, {"controller.type": "nmpc", "push.force": [0.0, 0.0]}, gains=gains,
                          debris=Debris(args.blocks, seed, args.height))
        s = r.summary()
        row = {"seed": seed, "finished": s["finished"], "recovered": s["recovered"], "fell": s["fell"],
               "fall_time_s": s["fall_time_s"], "fall_reason": s["fall_reason"],
               "max_dcm_error_m": s["max_dcm_error_m"], "max_foot_force_N": s["max_foot_force_N"],
               "foothold_error_rms_m": s["foothold_error_rms_m"], "touchdowns": s["touchdowns"],
               "qp_failures": s["qp_failures"], "ticks": s["ticks"], "wall_time_s": time.perf_counter() - t0}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    out = {"robot": args.robot, "blocks": args.blocks, "height_m": args.height, "uneven_support": not args.flat_support,
           "uneven_min_area_m2": gains.uneven_min_area,
           "finished": sum(r["finished"] for r in rows), "seeds": len(rows), "walks": rows,
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
    print(f"{args.robot}: {out['finished']} of {len(rows)} debris walks finished -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
