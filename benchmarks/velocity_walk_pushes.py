"""The continuous walk's 20 pushes of benchmarks/walking_results.py (part 3) with an intermediate
double support: 0.3 m/s, 0, 0.2 rad/s for 20 s with gait.double_support = DS, pushes at 0, 0.2,
0.4 s into the single support of steps 3..22 (nominal timing: the initial double support, then
T + DS per step), the 8 directions in turn in the walk's heading, each at 70 % of the straight
maximum read from walking_results.py's JSON (its "straight_max_push_N").

Usage: python benchmarks/velocity_walk_pushes.py WALKING.json [DS]   (DS default 0.1 s)
"""
from __future__ import annotations

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import dcmpc  # noqa: E402
from walking_results import DIRECTIONS, TIMES, rotate  # noqa: E402


def main() -> None:
    fmax = json.load(open(sys.argv[1], encoding="utf-8"))["straight_max_push_N"]
    ds = float(sys.argv[2]) if len(sys.argv) > 2 else 0.1
    T = 0.7
    ok, worst = 0, 0.0
    for i in range(20):
        step = 3 + i
        t_in = TIMES[i % 3]
        d = DIRECTIONS[i % 8]
        at = T * (step + 1) + ds * step + t_in  # step k's single support follows k double supports
        f = 0.7 * fmax[f"{d[0]:+.3f},{d[1]:+.3f}@{t_in}"]
        force = [f * v for v in rotate(d, 0.2 * T * step)]
        r = dcmpc.simulate({"gait": {"walk_velocity": [0.3, 0.0, 0.2], "walk_duration": 20.0, "double_support": ds},
                            "push": {"force": force, "at": at}})
        s = r.summary()
        ok += bool(s["recovered"])
        worst = max(worst, s["max_dcm_error_m"])
        print(f"push {i + 1:2d} at {at:5.2f} s, {t_in} s into step {step}, direction ({d[0]:+.2f}, {d[1]:+.2f}), "
              f"{f:.0f} N: recovered {s['recovered']}, max DCM error {s['max_dcm_error_m']:.3f} m", flush=True)
    print(f"double support {ds} s: {ok} / 20 recovered, largest max DCM error {worst:.3f} m")


if __name__ == "__main__":
    main()
