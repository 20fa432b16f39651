"""The ``ankle`` controller type: DCM feedback through the control ZMP only (C++:
``include/dcmpc/controllers/ankle.hpp``)."""
from __future__ import annotations

from typing import Any, Dict

from .. import _core
from ..fields import Choice, Float
from .registry import BuildContext, ControllerType, register


def build(params: Dict[str, Any], context: BuildContext):
    p = _core.AnkleParameters()
    p.law = getattr(_core.AnkleLaw, params["law"])
    p.gain = params["gain"]
    p.min_remaining_time = params["min_remaining_time"]
    p.omega = context.robot.omega()
    return _core.AnkleController(p)


ENTRY = register(ControllerType(
    name="ankle",
    description="DCM feedback through the control ZMP only (ankle strategy), saturated to the foot",
    keys={
        "law": Choice("deadbeat", "deadbeat: zero DCM error at the planned step end; proportional: gain * error",
                      choices=("deadbeat", "proportional")),
        "gain": Float(3.0, "gain of the proportional law (unused by deadbeat)", "", lo=0.0, hi=100.0),
        "min_remaining_time": Float(0.025, "floor of the remaining step time in the deadbeat law", "s",
                                    lo=1e-3, hi=1.0),
    },
    build=build,
    order=10,
))
