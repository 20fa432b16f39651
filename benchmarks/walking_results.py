"""Pushes inside a turn and during continuous walking (docs/results/walking.md).

1. The straight default walk's max push (dcmpc.max_push, 10 N grid, 0.05 s, the 2nd step, whose
   support foot is the right one) for 8 directions (every 45 degrees from forward) at 0, 0.2 and
   0.4 s into the step: forward and +-y are the reproduce map's points; the other directions are
   measured here the same way (no interpolation is needed: every direction/timing is a measured point).
2. A 90-degree turn of radius 1 m and a circle of radius 1 m (dcmpc.footsteps): the same 8
   directions, in the support foot's axes, at 70 % of that straight maximum, pushed at 0, 0.2, 0.4 s
   into a step inside the turn with the same support foot (right) as the straight map's step.
3. The continuous walk 0.3 m/s, 0, 0.2 rad/s for 20 s: pushes at 20 walk times (steps 3..22, at
   0, 0.2, 0.4 s into the step in turn, the 8 directions in turn, in the walk's heading at that
   step), each at 70 % of the straight maximum for its direction and timing; one walk per push.

Writes JSON (argv[1]), the top-view figure (argv[2]) and, with argv[3], a Markdown summary.
Progress on stderr.
Usage: python benchmarks/walking_results.py OUT.json FIGURE.png [OUT.md]
"""
from __future__ import annotations

import json
import math
import sys
import time

import dcmpc
from dcmpc import footsteps
from dcmpc.experiments.max_push import max_push
from dcmpc.plots import save, turning_top_view_figure

TIMES = (0.0, 0.2, 0.4)
DIRECTIONS = [(round(math.cos(a), 12), round(math.sin(a), 12)) for a in (k * math.pi / 4 for k in range(8))]
T0 = time.time()


def log(msg: str) -> None:
    print(f"[{time.time() - T0:6.0f} s] {msg}", file=sys.stderr, flush=True)


def straight_map() -> dict:
    out = {}
    for d in DIRECTIONS:
        for t in TIMES:
            r = max_push({"controller": {"type": "nmpc"}, "push": {"step": 2, "time": t, "duration": 0.05}},
                         direction=d, resolution=10.0)
            out[f"{d[0]:+.3f},{d[1]:+.3f}@{t}"] = r["max_force_N"]
            log(f"straight max push {d} at {t} s: {r['max_force_N']} N")
    return out


def rotate(d, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return [c * d[0] - s * d[1], s * d[0] + c * d[1]]


def plan_pushes(name: str, steps, k: int, fmax: dict) -> dict:
    heading = steps[k - 1]["yaw"]  # the support foot of step k landed in step k - 1
    runs = []
    for d in DIRECTIONS:
        for t in TIMES:
            f = 0.7 * fmax[f"{d[0]:+.3f},{d[1]:+.3f}@{t}"]
            force = [f * v for v in rotate(d, heading)]
            r = dcmpc.simulate({"gait": {"steps": steps}, "push": {"force": force, "step": k, "time": t}})
            s = r.summary()
            runs.append({"direction": d, "time_s": t, "force_N": f, "recovered": s["recovered"],
                         "max_dcm_error_m": s["max_dcm_error_m"]})
        log(f"{name}: direction {d} done")
    return {"step": k, "heading_rad": heading, "runs": runs,
            "recovered": sum(r["recovered"] for r in runs), "total": len(runs)}


def velocity_pushes(fmax: dict) -> dict:
    runs = []
    T = 0.7
    for i in range(20):
        step = 3 + i
        t_in = TIMES[i % 3]
        d = DIRECTIONS[i % 8]
        at = T * (step + 1) + t_in  # nominal start of the step: the initial double support, then T per step
        heading = 0.2 * T * step  # the support foot (step - 1) turned by yaw_rate T on every step so far
        f = 0.7 * fmax[f"{d[0]:+.3f},{d[1]:+.3f}@{t_in}"]
        force = [f * v for v in rotate(d, heading)]
        r = dcmpc.simulate({"gait": {"walk_velocity": [0.3, 0.0, 0.2], "walk_duration": 20.0},
                            "push": {"force": force, "at": at}})
        s = r.summary()
        runs.append({"at_s": at, "time_in_step_s": t_in, "direction": d, "force_N": f, "recovered": s["recovered"],
                     "max_dcm_error_m": s["max_dcm_error_m"], "end_time_s": s.get("end_time_s")})
        log(f"velocity walk push {i + 1}/20 at {at:.2f} s: recovered {s['recovered']}")
    return {"runs": runs, "recovered": sum(r["recovered"] for r in runs), "total": len(runs)}


def main() -> None:
    out_json, out_png = sys.argv[1], sys.argv[2]
    fmax = straight_map()
    turn = footsteps.turn_steps(math.pi / 2, 1.0)
    circle = footsteps.circle_steps(1.0)
    k_turn = 2 * (len(turn) // 4)   # even: a right support foot, as the straight map's step 2
    k_circle = 2 * (len(circle) // 4)
    res = {"straight_max_push_N": fmax,
           "turn_90deg_r1m": plan_pushes("turn", turn, k_turn, fmax),
           "circle_r1m": plan_pushes("circle", circle, k_circle, fmax),
           "velocity_walk_0.3_0_0.2_20s": velocity_pushes(fmax)}
    # figure: the +y (left, into the turn) push at 0.2 s in the turn
    d = (0.0, 1.0)
    f = 0.7 * fmax[f"{d[0]:+.3f},{d[1]:+.3f}@0.2"]
    force = [f * v for v in rotate(d, turn[k_turn - 1]["yaw"])]
    r = dcmpc.simulate({"gait": {"steps": turn}, "push": {"force": force, "step": k_turn, "time": 0.2}})
    save(turning_top_view_figure(r, title=f"90° turn, r = 1 m: {f:.0f} N push to the left at 0.2 s of step {k_turn}"),
         out_png)
    res["elapsed_s"] = round(time.time() - T0, 1)
    with open(out_json, "w") as fh:
        json.dump(res, fh, indent=1)
    if len(sys.argv) > 3:
        with open(sys.argv[3], "w") as fh:
            fh.write(markdown(res))
    log("done")


def _dir_name(d) -> str:
    names = {(1.0, 0.0): "+x (forward)", (0.0, 1.0): "+y (left)", (-1.0, 0.0): "-x (backward)",
             (0.0, -1.0): "-y (right)"}
    key = (round(d[0], 3) + 0.0, round(d[1], 3) + 0.0)
    return names.get(key, f"({d[0]:+.2f}, {d[1]:+.2f})")


def markdown(res: dict) -> str:
    lines = ["| direction (support foot's axes) | " + " | ".join(f"t = {t} s" for t in TIMES) + " |",
             "|---|" + "---:|" * len(TIMES)]
    for d in DIRECTIONS:
        lines.append(f"| {_dir_name(d)} | " + " | ".join(
            f"{res['straight_max_push_N'][f'{d[0]:+.3f},{d[1]:+.3f}@{t}']:.0f}" for t in TIMES) + " |")
    out = ["### Straight walk, max push [N] (0.05 s, the 2nd step)", ""] + lines + [""]
    for key, title in (("turn_90deg_r1m", "90° turn, radius 1 m"), ("circle_r1m", "circle, radius 1 m")):
        r = res[key]
        out += [f"### {title}: step {r['step']} (support heading {r['heading_rad']:.3f} rad), "
                f"{r['recovered']} / {r['total']} recovered", "",
                "| direction | " + " | ".join(f"t = {t} s" for t in TIMES) + " |", "|---|" + "---:|" * len(TIMES)]
        for d in DIRECTIONS:
            cells = []
            for t in TIMES:
                run = next(x for x in r["runs"] if tuple(x["direction"]) == tuple(d) and x["time_s"] == t)
                cells.append(f"{run['force_N']:.0f} N {'yes' if run['recovered'] else '**no**'}")
            out.append(f"| {_dir_name(d)} | " + " | ".join(cells) + " |")
        out.append("")
    v = res["velocity_walk_0.3_0_0.2_20s"]
    out += [f"### Continuous walk 0.3 m/s, 0, 0.2 rad/s for 20 s: {v['recovered']} / {v['total']} recovered", "",
            "| push at [s] | into the step [s] | direction | force [N] | recovered | max DCM error [m] |",
            "|---:|---:|---|---:|---|---:|"]
    for run in v["runs"]:
        out.append(f"| {run['at_s']:.2f} | {run['time_in_step_s']} | {_dir_name(run['direction'])} | "
                   f"{run['force_N']:.0f} | {'yes' if run['recovered'] else '**no**'} | {run['max_dcm_error_m']:.3f} |")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    main()
