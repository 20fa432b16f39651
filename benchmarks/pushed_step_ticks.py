#!/usr/bin/env python3
"""Per-tick reading of one pushed walk's first 0.5 s after the push start (the LIPFM default walk, push at the
2nd step, 0.05 s): when the pushed step touches down, and per tick the planned delta T, the DCM error, the
walker's reference DCM (and the unpushed walk's), the ankle and hip commands.

Usage: python benchmarks/pushed_step_ticks.py [--force N] [--time S] [--direction DX DY] [--controller JSON ...]
(default: +y, t = 0.5 s, 640 N; one walk per --controller JSON, e.g. '{"disturbance_stages": 1}'
'{"disturbance_stages": 1, "adapted_offset": 2}'; a few seconds per walk).
"""
import argparse
import json

import numpy as np

from dcmpc.simulation import simulate

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--force", type=float, default=640.0)
ap.add_argument("--time", type=float, default=0.5)
ap.add_argument("--direction", nargs=2, type=float, default=[0.0, 1.0])
ap.add_argument("--controller", nargs="+", default=['{"disturbance_stages": 1}'])
args = ap.parse_args()
d = np.asarray(args.direction) / np.linalg.norm(args.direction)
axis = "y" if abs(d[1]) >= abs(d[0]) else "x"
ticks = list(range(0, 30, 2)) + list(range(30, 200, 10)) + [300, 400, 500]
for text in args.controller:
    ctl = {"type": "nmpc", **json.loads(text)}
    push = {"step": 2, "time": args.time, "duration": 0.05}
    r = simulate({"controller": ctl, "push": {**push, "force": list(args.force * d)}})
    u = simulate({"controller": ctl, "push": {**push, "force": [0.0, 0.0]}})
    i0 = int(np.argmax(np.hypot(r.push_force_x, r.push_force_y) > 0))
    ends = [k + 1 for k in range(i0, len(r.phase) - 1) if r.phase[k + 1] != r.phase[k]][:3]
    print(f"{text}: {'recovered' if r.recovered else 'FELL'}; phase changes at push + "
          + ", ".join(f"{(r.t[k] - r.t[i0]) * 1e3:.0f} ms" for k in ends))
    for k in ticks:
        j = i0 + k
        if j >= len(r.t) or j >= len(u.t):
            break
        print(f"  +{k:3d} ms  phase {int(r.phase[j])}  dT {r.step_time_change[j]:+.4f} s  "
              f"err_{axis} {r['dcm_error_' + axis][j]:+.3f}  ref_{axis} {r['dcm_ref_' + axis][j]:+.3f} "
              f"(unpushed {u['dcm_ref_' + axis][j]:+.3f})  ankle_{axis} {r['zmp_offset_' + axis][j]:+.3f} m  "
              f"hip {r['hip_accel_cmd_' + ('roll' if axis == 'y' else 'pitch')][j]:+.2f} rad/s^2  "
              f"du_{axis} {r['step_position_change_' + axis][j]:+.3f}  db_{axis} {r['dcm_offset_change_' + axis][j]:+.3f} m")
