"""Weight tuning of the consistent NMPC by a held-in / held-out procedure (a measurement, not a test).

Procedure (docs/gap.md, "Weights"):

1. candidates: the Table I flat-foot weights and a few changes suggested by ``dcmpc gap`` (the NMPC leans
   on the DCM-offset slack and under-uses hip and ankle; a cheaper lateral step position was the one knob
   that moved the map), ``ROUND_1``; then a second round (the rest of ``CANDIDATES``) from what round 1
   left worst;
2. objective on the **held-in** push timings (off the map's grid: t = 0.05, 0.25, 0.45 s of the 2nd step,
   forward, +y and -y, 0.05 s pushes): the worst share max push / certified ceiling upper bound, ties by
   the mean share;
3. the best candidate is then judged on the map's own 21 points (t = 0 ... 0.6 s), which no tuning run used
   (``--judge NAME``).

Writes benchmarks/results/tune_weights.{json,md} (or --out PREFIX); a progress line per point on stderr.
Points are independent and run in ``--workers`` processes.

    python benchmarks/tune_weights.py [--workers 2] [--times 0.05 0.25 0.45] [--candidates A B ...]
    python benchmarks/tune_weights.py --judge NAME --times 0 0.1 0.2 0.3 0.4 0.5 0.6 --out PREFIX

Runs kept: benchmarks/results/tune_weights_round1, _round2 (held-in), _judge (the map grid).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

DIRECTIONS = {"+x": (1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}
W = "controller.weights."
CANDIDATES = {
    "flat-foot": {},
    "du1": {W + "step_position": [1.0, 1.0]},
    "du10": {W + "step_position": [1.0, 10.0]},
    "du1-db1e4": {W + "step_position": [1.0, 1.0], W + "dcm_offset": [1e4, 1e4]},
    "du1-hip": {W + "step_position": [1.0, 1.0], W + "hip": [1e-2, 1e-3]},
    "du1-pc10": {W + "step_position": [1.0, 1.0], W + "zmp_offset": [10.0, 10.0]},
    "du1-db1e4-hip-pc10": {W + "step_position": [1.0, 1.0], W + "dcm_offset": [1e4, 1e4], W + "hip": [1e-2, 1e-3],
                           W + "zmp_offset": [10.0, 10.0]},
    # round 2 (after round 1: the worst held-in point, +y at 0.45 s, did not move; docs/gap.md: at late +y
    # pushes the NMPC does not end the pushed step at once) - a cheaper step-time change
    "dT10": {W + "step_time": 10.0},
    "du1-dT10": {W + "step_position": [1.0, 1.0], W + "step_time": 10.0},
    "du1-dT1": {W + "step_position": [1.0, 1.0], W + "step_time": 1.0},
    "du1-dT1-hip": {W + "step_position": [1.0, 1.0], W + "step_time": 1.0, W + "hip": [1e-2, 1e-3]},
    "du1-dT1-db1e4": {W + "step_position": [1.0, 1.0], W + "step_time": 1.0, W + "dcm_offset": [1e4, 1e4]},
}
ROUND_1 = ["flat-foot", "du1", "du10", "du1-db1e4", "du1-hip", "du1-pc10", "du1-db1e4-hip-pc10"]


def _point(name: str, label: str, t: float, resolution: float) -> dict:
    from dcmpc.experiments.ceiling_bound import certified_ceiling
    from dcmpc.experiments.max_push import max_push

    ov = {"controller.type": "nmpc", "controller.preset": "flat-foot", **CANDIDATES.get(name, {})}
    if name not in CANDIDATES:  # a packaged preset (baseline-flat-foot: the sequential baseline)
        ov["controller.preset"] = name
        if name.startswith("baseline"):
            ov["controller.type"] = "baseline"
    d = DIRECTIONS[label]
    t0 = time.perf_counter()
    mp = max_push(None, ov, direction=d, step=2, time_s=t, duration=0.05, resolution=resolution, start=320.0,
                  check_monotone=False)
    c = certified_ceiling({"controller": {"type": "nmpc"}}, direction=d, step=2, time_s=t, duration=0.05,
                          search=False, feasible_plan=False)
    return {"candidate": name, "push": label, "time_s": t, "max_force_N": mp["max_force_N"],
            "ceiling_upper_N": c["upper_bound_N"], "share": mp["max_force_N"] / c["upper_bound_N"],
            "share_with_resolution": (mp["max_force_N"] + resolution) / c["upper_bound_N"],
            "wall_time_s": time.perf_counter() - t0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--times", nargs="+", type=float, default=[0.05, 0.25, 0.45])
    p.add_argument("--candidates", nargs="+", default=ROUND_1)
    p.add_argument("--judge", nargs="+", help="evaluate these candidates/presets instead (e.g. on the map grid)")
    p.add_argument("--resolution", type=float, default=10.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "tune_weights"))
    args = p.parse_args(argv)
    names = args.judge or args.candidates
    jobs = [(n, label, t) for n in names for label in DIRECTIONS for t in args.times]
    rows = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        futures = {ex.submit(_point, n, label, t, args.resolution): (n, label, t) for n, label, t in jobs}
        for fut in as_completed(futures):
            r = fut.result()
            rows.append(r)
            print(f"[{len(rows)}/{len(jobs)}] {r['candidate']} {r['push']} t={r['time_s']:g}: {r['max_force_N']:.0f} N "
                  f"/ {r['ceiling_upper_N']:.1f} N = {100 * r['share']:.1f} % ({time.perf_counter() - t0:.0f} s)",
                  file=sys.stderr, flush=True)
    summary = {}
    for n in names:
        mine = [r for r in rows if r["candidate"] == n]
        summary[n] = {"worst_share": min(r["share"] for r in mine), "mean_share": sum(r["share"] for r in mine) /
                      len(mine), "worst_share_with_resolution": min(r["share_with_resolution"] for r in mine)}
    ranked = sorted(names, key=lambda n: (-summary[n]["worst_share"], -summary[n]["mean_share"]))
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out + ".json", "w") as f:
        json.dump({"times_s": args.times, "candidates": {n: CANDIDATES.get(n, "preset") for n in names},
                   "summary": summary, "ranked": ranked, "rows": rows}, f, indent=1)
    key = lambda r: (names.index(r["candidate"]), list(DIRECTIONS).index(r["push"]), r["time_s"])  # noqa: E731
    lines = [f"# Weight tuning (benchmarks/tune_weights.py), timings {args.times} s", "",
             "| candidate | worst share | mean share | worst (max + resolution)/ceiling |", "|---|---:|---:|---:|"]
    lines += [f"| {n} | {100 * summary[n]['worst_share']:.1f} % | {100 * summary[n]['mean_share']:.1f} % | "
              f"{100 * summary[n]['worst_share_with_resolution']:.1f} % |" for n in ranked]
    lines += ["", "| candidate | push | t [s] | max [N] | ceiling upper bound [N] | share |", "|---|---|---:|---:|---:|---:|"]
    lines += [f"| {r['candidate']} | {r['push']} | {r['time_s']:g} | {r['max_force_N']:.0f} | {r['ceiling_upper_N']:.1f} | "
              f"{100 * r['share']:.1f} % |" for r in sorted(rows, key=key)]
    lines += ["", f"{len(rows)} points in {time.perf_counter() - t0:.0f} s with {args.workers} workers."]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print(args.out + ".md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
