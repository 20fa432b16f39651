"""The certified ceiling at every point of the Fig. 4 map beside the local search's (a measurement, not a test).

For forward, +y and -y pushes of 0.05 s at t = 0 ... 0.6 s of the 2nd step (the default walk and flat-foot
limits), :func:`dcmpc.experiments.ceiling_bound.certified_ceiling`: the upper bound over every whole-tick
step timing, the lower value (a timing that attains it), their gap, the local search's value and how much
the ceiling moved, the force of the per-tick plan with the exact torso model. Writes
benchmarks/results/certified_ceiling.{md,json} (or --out PREFIX); one progress line per point on stderr.

    python benchmarks/certified_ceiling.py [--times 0 0.1 ...] [--out PREFIX]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

from dcmpc.experiments.ceiling_bound import certified_ceiling

DIRECTIONS = {"+x": (1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--times", nargs="+", type=float, default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "certified_ceiling"))
    p.add_argument("--table-only", action="store_true", help="rewrite OUT.md from OUT.json (no computation)")
    args = p.parse_args(argv)
    rows = []
    t0 = time.perf_counter()
    if args.table_only:
        with open(args.out + ".json") as f:
            rows = json.load(f)
        args.times = []
    n = len(DIRECTIONS) * len(args.times)
    for name, d in DIRECTIONS.items():
        for t in args.times:
            r = certified_ceiling({"controller": {"type": "nmpc"}}, direction=d, step=2, time_s=t, duration=0.05)
            r["label"] = name
            rows.append(r)
            print(f"[{len(rows)}/{n}] {name} t={t:g} s: upper {r['upper_bound_N']:.3f} N, lower "
                  f"{r['lower_bound_N']:.3f} N, search {r['search_ceiling_N']:.3f} N, plan "
                  f"{r['feasible_plan_N']:.3f} N ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    if not args.table_only:
        with open(args.out + ".json", "w") as f:
            json.dump(rows, f, indent=1)
    lines = ["# Certified ceiling on the Fig. 4 map (benchmarks/certified_ceiling.py)", "",
             "Upper bound: exact dynamic programme over every whole-tick step timing; lower: a timing attaining "
             "it, all constraints; search: the local search of ceiling_max_push; moved = upper - search; plan: "
             "the per-tick plan with the exact torso model at that timing (feasible).", "",
             "| push | t [s] | upper [N] | lower [N] | gap | search [N] | moved [N] | plan [N] | timing of the lower "
             "value [s] |", "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        durations = ", ".join(f"{x:.3f}" for x in (r["step_durations_s"] or []))
        lines.append(f"| {r['label']} | {r['time_s']:g} | {r['upper_bound_N']:.3f} | {r['lower_bound_N']:.3f} | "
                     f"{abs(r['gap']):.1e} | {r['search_ceiling_N']:.3f} | "
                     f"{r['upper_bound_N'] - r['search_ceiling_N']:+.1e} | {r['feasible_plan_N']:.3f} | {durations} |")
    wall = sum(r["wall_time_s"] for r in rows)
    lines += ["", f"{len(rows)} points, {wall:.0f} s of certified_ceiling calls (with the search; shared 2-core "
              "machine)."]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(args.out + ".md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
