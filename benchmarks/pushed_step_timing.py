#!/usr/bin/env python3
"""Why the NMPC ends a pushed step later than the ceiling (docs/gap.md, "The pushed step's timing").

Usage: python benchmarks/pushed_step_timing.py OUT.json [--direction DX DY] [--time S] [--force F]
[--preset P] (default: +y, t = 0.5 s into the 2nd step, 0.05 s push at 620 N, the first force the default
NMPC loses there; about 1 min). For that walk it prints and writes

1. per tick after the push start: the walk's step-time change, and the same recorded problem solved again
   by a fresh controller with the default SQP (3 iterations) and a converged one (50 iterations,
   tolerance 1e-10): delta T_0, its bounds, delta u_0,y and its bounds, the SQP iterations;
2. at push + 25 ms: stage 0's part of the cost (w_db delta b_0^2 per axis and w_dT delta T_0^2) over
   delta T_0 on a 1 ms grid with stage 0's other variables held at the converged solution, and the
   minimiser of the x part, the y part and their sum (the end-of-step relation, docs/formulation.md §3);
3. the walk's step durations from the pushed step on, and the certified ceiling's axis maximum
   (dcmpc.experiments.ceiling_bound) with the pushed step's end held no earlier than the push start +
   0, 20, 50, 80 ms and than the walk's own touchdown;
4. the reference's own CMP z_ref (from the logged reference DCM, z = (xi_ref,k+1 - a xi_ref,k) / (1 - a),
   a = e^{omega dt}) against the support foothold: max |u - z_ref| in the 100 ms after the pushed step's
   touchdown (its first tick, where the footholds shift, left out), and mean / max in single support of
   the unpushed walk.
"""
import argparse
import json
import math

import numpy as np

from dcmpc.experiments.ceiling import setup
from dcmpc.experiments.ceiling_bound import axis_maximum
from dcmpc.recording import record_problems
from dcmpc.simulation import resolve, simulate

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("out")
ap.add_argument("--direction", nargs=2, type=float, default=[0.0, 1.0])
ap.add_argument("--time", type=float, default=0.5)
ap.add_argument("--force", type=float, default=620.0)
ap.add_argument("--preset", default="flat-foot")
args = ap.parse_args()
d = np.array(args.direction) / np.linalg.norm(args.direction)
push = {"push.step": 2, "push.time": args.time, "push.duration": 0.05, "controller.preset": args.preset}
pushed = {**push, "push.force": [float(args.force * d[0]), float(args.force * d[1])]}
S, T_, DU_Y, DB, HIP = 11, 8, 5, 6, 9
out = {"point": {"direction": list(d), "time_s": args.time, "force_N": args.force, "preset": args.preset}}

# 1. the walk's delta T against fresh default and converged SQPs on the same problems
rec = record_problems(None, every=1, overrides=pushed)
probs, walk, outs = rec
summary = walk.summary()
t0 = summary["push_start_time_s"]
times = np.array([p["time"] for p in probs])
i0 = int(np.flatnonzero(times >= t0 - 1e-9)[0])
phase0 = probs[i0]["phase"]


def controller(extra):
    sc = resolve(None, {**pushed, **extra})
    return sc.build_controller(sc.core_parameters())


rows = []
for k in range(0, 50, 5):
    if probs[i0 + k]["phase"] != phase0:
        break
    p = probs[i0 + k]
    row = {"after_push_s": round(float(p["time"] - t0), 4), "dcm_error_m": [float(x) for x in p["dcm_error"]],
           "walk_step_time_change_s": float(outs[i0 + k]["step_time_change"])}
    for tag, extra in (("default", {}), ("converged", {"controller.max_sqp_iterations": 50,
                                                       "controller.sqp_tolerance": 1e-10})):
        r = controller(extra).solve(p)
        v, lb, ub = (np.asarray(r[n]) for n in ("solution", "lower", "upper"))
        row[tag] = {"step_time_change_s": float(v[T_]), "bounds_s": [float(lb[T_]), float(ub[T_])],
                    "step_change_y_m": float(v[DU_Y]), "step_change_y_bounds_m": [float(lb[DU_Y]), float(ub[DU_Y])],
                    "sqp_iterations": int(r["sqp_iterations"])}
    rows.append(row)
    c = row["converged"]
    print(f"push+{row['after_push_s']*1e3:3.0f} ms err_y {row['dcm_error_m'][1]:+.3f}: walk dT {row['walk_step_time_change_s']:+.4f}"
          f" | default {row['default']['step_time_change_s']:+.4f} | converged {c['step_time_change_s']:+.4f}"
          f" in [{c['bounds_s'][0]:+.3f}, {c['bounds_s'][1]:+.3f}] ({c['sqp_iterations']} SQP it.),"
          f" du_0y {c['step_change_y_m']:+.4f} in [{c['step_change_y_bounds_m'][0]:+.4f}, {c['step_change_y_bounds_m'][1]:+.4f}]")
out["sqp"] = rows

# 2. stage 0's cost over delta T_0 at push + 25 ms (the relation with stage 0's other variables held)
p = probs[i0 + 25]
ctl = controller({"controller.max_sqp_iterations": 50, "controller.sqp_tolerance": 1e-10})
r = ctl.solve(p)
v = np.asarray(r["solution"])
w = float(summary["nmpc_parameters"]["omega_per_s"])
E, rr = float(r["time_lever"][0]), np.asarray(r["dcm_ref_lever"])[0]
xi, du, db, dT = np.asarray(p["dcm_error"]), v[4:6], v[DB:DB + 2], v[T_]
G = E * math.exp(w * dT)
c = (db + du - rr * (G - E) - xi * G) / (1.0 - G)  # stage 0's whole CMP offset, from the relation at the solution
wdb = np.array(summary["nmpc_parameters"]["weights"]["dcm_offset"])
wdt = summary["nmpc_parameters"]["weights"]["step_time"]
grid = np.arange(float(np.asarray(r["lower"])[T_]), 1e-9, 0.001)
Gs = E * np.exp(w * grid)
dbs = rr[None, :] * (Gs[:, None] - E) + (xi - c)[None, :] * Gs[:, None] + c[None, :] - du[None, :]
cx, cy, ct = wdb[0] * dbs[:, 0] ** 2, wdb[1] * dbs[:, 1] ** 2, wdt * grid ** 2
best = {"x": float(grid[np.argmin(cx)]), "y": float(grid[np.argmin(cy)]), "x+y+dT": float(grid[np.argmin(cx + cy + ct)])}
out["stage0_tradeoff"] = {"after_push_s": float(p["time"] - t0), "solution_step_time_change_s": float(dT),
                          "argmin_step_time_change_s": best,
                          "at_earliest": {"step_time_change_s": float(grid[0]), "offset_change_m": [float(x) for x in dbs[0]]}}
print(f"push+25 ms: stage 0's delta T_0 = {dT:+.4f} s; minimiser of the x part {best['x']:+.3f}, y part {best['y']:+.3f},"
      f" sum {best['x+y+dT']:+.3f}; at the earliest end ({grid[0]:+.3f}) delta b_0 = ({dbs[0,0]:+.4f}, {dbs[0,1]:+.4f}) m")

# 3. step durations and the ceiling with the pushed step's end held back
ps = np.array(summary["phase_start_times_s"])
p_idx = int(phase0)
durations = [float(x) for x in np.diff(ps)[p_idx:p_idx + 4]]
touchdown_after_push = float(ps[p_idx + 1] - t0)
out["walk"] = {"outcome": summary["outcome"], "step_durations_s": durations, "touchdown_after_push_s": touchdown_after_push}
ceil = {}
for hold in (0.0, 0.02, 0.05, 0.08, round(touchdown_after_push, 3)):
    st = setup({"controller": {"type": "nmpc", "preset": args.preset}},
               {"push.step": 2, "push.time": args.time, "push.duration": 0.05}, direction=tuple(d))
    lo, hi = st.ranges[0]
    st.ranges[0] = (max(lo, st.prob.elapsed_ticks + int(round(hold / st.prob.tick))), hi)
    f, ticks = axis_maximum(st, int(np.argmax(np.abs(d))))
    ceil[f"{hold:.3f}"] = {"force_N": float(f), "step_durations_s": [t * st.prob.tick for t in ticks[:3]]}
    print(f"ceiling with the pushed step ending >= push + {hold*1e3:3.0f} ms: {f:.1f} N, steps {[round(t * st.prob.tick, 3) for t in ticks[:3]]}")
out["ceiling_pushed_step_held"] = ceil
print(f"walk ({summary['outcome']}): steps from the pushed one {[round(x, 3) for x in durations]}, touchdown push + {touchdown_after_push*1e3:.0f} ms")

# 4. the reference's own CMP against the foothold
def reference_cmp_offset(res):
    xr = np.column_stack([res["dcm_ref_x"], res["dcm_ref_y"]])
    u = np.column_stack([res["zmp_ref_x"], res["zmp_ref_y"]])
    a = math.exp(w * (res["t"][1] - res["t"][0]))
    z = (xr[1:] - a * xr[:-1]) / (1.0 - a)
    return res["t"][:-1], u[:-1] - z, res["support"][:-1].astype(int), res["phase"][:-1].astype(int)

t, off, sup, ph = reference_cmp_offset(walk)
k_td = int(np.flatnonzero(ph == p_idx + 1)[0])
win = slice(k_td + 1, k_td + 101)
unp = simulate(None, {**push, "push.force": [0.0, 0.0]})
_, off0, sup0, _ = reference_cmp_offset(unp)
ss = sup0 != 0
out["reference_cmp"] = {"after_touchdown_max_m": [float(x) for x in np.abs(off[win]).max(0)],
                        "unpushed_single_support_mean_m": [float(x) for x in np.abs(off0[ss]).mean(0)],
                        "unpushed_single_support_max_m": [float(x) for x in np.abs(off0[ss]).max(0)]}
rc = out["reference_cmp"]
print(f"|u - z_ref| after the touchdown (100 ms): max ({rc['after_touchdown_max_m'][0]:.3f}, {rc['after_touchdown_max_m'][1]:.3f}) m;"
      f" unpushed walk, single support: mean ({rc['unpushed_single_support_mean_m'][0]:.4f}, {rc['unpushed_single_support_mean_m'][1]:.4f}),"
      f" max ({rc['unpushed_single_support_max_m'][0]:.3f}, {rc['unpushed_single_support_max_m'][1]:.3f}) m")
with open(args.out, "w") as fh:
    json.dump(out, fh, indent=1)
