"""Walk a 90-degree turn of radius 1 m (a footstep plan given as data), push the robot to the left
in the middle of the turn, and save the top view.

    python examples/turning_push.py [OUT.png]
"""
from __future__ import annotations

import math
import sys

import dcmpc
from dcmpc import footsteps
from dcmpc.plots import save, turning_top_view_figure


def main(out: str = "turning_push.png") -> dict:
    steps = footsteps.turn_steps(math.pi / 2, 1.0)   # straight, a 1 m arc, straight
    k = 2 * (len(steps) // 4)                        # a step inside the turn
    heading = steps[k - 1]["yaw"]                    # the support foot's heading in that step
    force = [-250.0 * math.sin(heading), 250.0 * math.cos(heading)]  # 250 N to the robot's left
    result = dcmpc.simulate({"gait": {"steps": steps},
                             "push": {"force": force, "step": k, "time": 0.2, "duration": 0.05}})
    save(turning_top_view_figure(result, title=f"90° turn: 250 N to the left at 0.2 s of step {k}"), out)
    summary = result.summary()
    print(f"recovered: {summary['recovered']}, max |DCM error| {summary['max_dcm_error_m']:.3f} m; wrote {out}")
    return summary


if __name__ == "__main__":
    main(*sys.argv[1:2])
