"""The reaction-delay (information-limited) bound at every point of the Fig. 4 map (a measurement, not a test).

For forward, +y and -y pushes of 0.05 s at t = 0 ... 0.6 s of the 2nd step (the default walk, flat-foot limits),
:func:`dcmpc.experiments.ceiling_bound.causal_ceiling` (docs/ceiling.md §8): the clairvoyant (certified)
ceiling, the bound with every input of the first D after the push start fixed to the unpushed walk's for
each D of ``--delays``, and, given a map (the JSON of ``benchmarks/straight_map.py``), the controller's share
(max + 10 N) / bound and its equivalent reaction delay: the largest whole-tick D whose bound is still
>= max + 10 N. Writes OUT.{md,json}; one progress line per point on stderr.

    python benchmarks/causal_ceiling.py --map MAP.json [--label NAME] [--delays 0.001 0.005 ...]
        [--times 0 0.1 ...] [--out PREFIX]
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time

from dcmpc.experiments.ceiling_bound import causal_ceiling

DIRECTIONS = {"+x": ((1.0, 0.0), "forward"), "+y": ((0.0, 1.0), "+y"), "-y": ((0.0, -1.0), "-y")}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", help="straight_map.py JSON of the controller (keys 'forward t=0.0', ...)")
    p.add_argument("--label", default="controller", help="the controller's name in the table")
    p.add_argument("--resolution", type=float, default=10.0, help="the map's force grid [N] (default 10)")
    p.add_argument("--delays", nargs="+", type=float, default=[0.001, 0.005, 0.01, 0.02])
    p.add_argument("--times", nargs="+", type=float, default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "causal_ceiling"))
    p.add_argument("--push-future", action="store_true",
                   help="also the interval of the ceiling without knowing the push's duration (push_future)")
    p.add_argument("--table-only", action="store_true", help="rewrite OUT.md from OUT.json (no computation)")
    args = p.parse_args(argv)
    cmap = {}
    if args.map:
        with open(args.map) as f:
            cmap = json.load(f)
    rows = []
    t0 = time.perf_counter()
    if args.table_only:
        with open(args.out + ".json") as f:
            rows = json.load(f)
        args.times = []
    for name, (d, key) in DIRECTIONS.items():
        for t in args.times:
            mx = cmap.get(f"{key} t={t}")
            force = None if mx is None else float(mx) + args.resolution
            base = dict(direction=d, step=2, time_s=t, duration=0.05)
            r0 = causal_ceiling({"controller": {"type": "nmpc"}}, **base, reaction_delay=0.0, force=force,
                                push_future=args.push_future)
            row = {"label": name, "time_s": t, "clairvoyant_N": r0["clairvoyant_upper_bound_N"],
                   "max_push_N": mx, "equivalent_delay_s": r0["equivalent_delay_s"], "bounds_N": {},
                   "nonanticipative": r0["nonanticipative"]}
            for dl in args.delays:
                r = causal_ceiling({"controller": {"type": "nmpc"}}, **base, reaction_delay=dl)
                row["bounds_N"][str(dl)] = r["upper_bound_N"]
            rows.append(row)
            print(name, t, round(row["clairvoyant_N"], 2), {k: round(v, 2) for k, v in row["bounds_N"].items()},
                  row["equivalent_delay_s"], f"{time.perf_counter() - t0:.0f}s", file=sys.stderr, flush=True)
    if not args.table_only:
        with open(args.out + ".json", "w") as f:
            json.dump(rows, f, indent=1)
    future = any(r.get("nonanticipative") for r in rows)
    head = ["push", "t [s]", "clairvoyant [N]"] + [f"D = {1000 * dl:g} ms [N]" for dl in args.delays]
    if future:
        head += ["push's duration unknown: lower value [N] (its pushed step's end, ticks after the push)", "upper bound [N]"]
    if cmap:
        head += [f"{args.label} max [N]", "share clairvoyant", f"share D = {1000 * args.delays[0]:g} ms",
                 "equivalent delay [ms]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["label"], f"{r['time_s']:g}", f"{r['clairvoyant_N']:.1f}"]
        cells += [f"{r['bounds_N'][str(dl)]:.1f}" for dl in args.delays]
        if future:
            na = r.get("nonanticipative") or {}
            low = na.get("lower_value_N")
            cells += ["" if low is None else f"{low:.1f} ({na['lower_end_ticks']})",
                      "" if not na else f"{na['upper_bound_N']:.1f}"]
        if cmap:
            mx = r["max_push_N"]
            share = "" if mx is None else f"{100 * (mx + args.resolution) / r['clairvoyant_N']:.1f} %"
            share1 = "" if mx is None else f"{100 * (mx + args.resolution) / r['bounds_N'][str(args.delays[0])]:.1f} %"
            eq = r["equivalent_delay_s"]
            cells += ["" if mx is None else f"{mx:g}", share, share1,
                      "> clairvoyant" if eq is None else f"{1000 * eq:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    with open(args.out + ".md", "w") as f:
        f.write(f"# The reaction-delay bound at the map's points (`python benchmarks/causal_ceiling.py "
                f"{shlex.join(a for a in (argv if argv is not None else sys.argv[1:]) if a != '--table-only')}`)\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
