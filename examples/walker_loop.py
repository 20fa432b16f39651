"""Drive the walking pattern and the NMPC from your own loop with the bound classes: ``Walker.step``
returns a ``WalkerTargets`` per tick, the controller's command is a ``ControllerOutput``, and a single
problem is a ``ControllerInput`` (all typed by the shipped ``dcmpc/_core.pyi``).

    python examples/walker_loop.py

The plant here is the exact linear inverted pendulum (the LIPFM without the flywheel) at 1 kHz; put
your robot's state estimate in its place.
"""
from __future__ import annotations

import math
from typing import List

import numpy as np

import dcmpc
from dcmpc import ControllerInput, ControllerOutput, WalkerTargets, _core
from dcmpc.simulation import resolve


def lipm_step(com: np.ndarray, vel: np.ndarray, cmp: np.ndarray, omega: float, h: float) -> None:
    """One exact LIPM step of length h [s] about the CMP, in place."""
    c, s = math.cosh(omega * h), math.sinh(omega * h)
    com_next = cmp + (com - cmp) * c + vel / omega * s
    vel[:] = omega * (com - cmp) * s + vel * c
    com[:] = com_next


def main() -> List[WalkerTargets]:
    scenario = resolve(None, {"controller.type": "nmpc"})  # the default walk, NMPC (Table I defaults)
    core = scenario.core_parameters()
    controller: _core.Controller = scenario.build_controller(core)
    walker = _core.Walker(core.robot, core.gait, core.settings, controller)
    h, omega = core.settings.tick, core.robot.omega()
    com, vel = np.array(core.gait.origin, dtype=float), np.zeros(2)
    zero = np.zeros(2)
    log: List[WalkerTargets] = []
    while True:
        targets = walker.step(com + vel / omega, zero, zero)
        if targets is None:  # the walk is finished
            break
        lipm_step(com, vel, np.asarray(targets.cmp), omega, h)
        log.append(targets)
    last: ControllerOutput = log[-1].command
    print(f"{len(log)} ticks, {walker.stats()['controller_calls']} NMPC calls, last status {last.status.name}, "
          f"final |DCM error| {float(np.hypot(*log[-1].dcm_error)):.2e} m")

    # one problem by hand: the input of a recorded call, changed and solved again
    problems, _, _ = dcmpc.record_problems({"controller": {"type": "nmpc"}}, every=500)
    problem: ControllerInput = ControllerInput.from_dict(problems[2])
    problem.dcm_error[0] += 0.02  # 2 cm more forward DCM error [m]
    command = controller.compute(problem)
    print(f"{problem!r}\n -> {command!r}")
    return log


if __name__ == "__main__":
    main()
