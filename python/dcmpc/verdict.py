"""The one definition of "recovered", and the words that say why a walk is not.

A walk is **recovered** when

1. the whole push was applied (``push_complete``: a push that outlasts the walk is not judged as
   recovered after a part of it),
2. it did not fall (``fell``: |DCM error| never above ``simulation.fall_dcm_error``), and
3. it came to rest (``came_to_rest``): its final double support is a standing phase that lasts
   until the DCM has settled (|DCM error| <= ``simulation.rest_dcm_error``) inside the support
   region of the final stance, where the ZMP can hold it (capturable); it is extended for up to
   ``simulation.standing_time_max`` (2 s) beyond its nominal 0.7 s, so that a push late in the walk
   is judged after the robot had time to settle.

Where the walk ended is not part of it: a walk that stepped elsewhere to recover is recovered (every
later foothold moves with a step change); ``end_distance_from_plan_m`` in the summary says how far
the final stance is from the planned one. The C++ loop computes the same conjunction
(``SimulationSummary::recovered()``, ``walking_loop.hpp``); the LIPFM walks, the full-body walks,
``max-push``, the Fig. 4 maps, the soak and the ceiling (whose end condition is the same capture
region, docs/ceiling.md) all judge by it.
"""
from __future__ import annotations

import math
from typing import Any, Mapping


def recovered(summary: Mapping[str, Any]) -> bool:
    """The verdict from a summary's ``finished``, ``fell``, ``push_complete`` and ``came_to_rest``."""
    return bool(summary["finished"] and not summary["fell"] and summary["push_complete"]
                and summary["came_to_rest"])


def outcome(summary: Mapping[str, Any], rest_dcm_error: float) -> str:
    """``"recovered"`` or the reason it is not, in one phrase: ``"FELL at 3.031 s"`` (``"... while pushed
    (48.7 of 300.0 N·s applied)"`` when the push had not ended),
    ``"NOT RECOVERED: the push outlasted the walk (24.0 of 300.0 N·s applied)"``,
    ``"NOT RECOVERED: not at rest after 2.00 s of standing (|DCM error| 0.012 m; at rest: <= 0.005 m,
    inside the final support)"``, ``"did not finish (log capacity)"``."""
    applied = math.hypot(*summary["applied_impulse_Ns"])
    planned = math.hypot(*summary["planned_impulse_Ns"])
    if summary["fell"]:
        acting = "" if summary["push_complete"] else f" while pushed ({applied:.1f} of {planned:.1f} N·s applied)"
        return f"FELL at {summary['fall_time_s']:.3f} s{acting}"
    if not summary["push_complete"]:
        return f"NOT RECOVERED: the push outlasted the walk ({applied:.1f} of {planned:.1f} N·s applied)"
    if not summary["finished"]:
        return "did not finish (the walk reached its tick budget)"
    if not summary["came_to_rest"]:
        err = math.hypot(*summary["final_dcm_error_m"])
        return (f"NOT RECOVERED: not at rest after {summary['standing_time_s']:.2f} s of standing (|DCM error| "
                f"{err:.3f} m; at rest: <= {rest_dcm_error:g} m, inside the final support)")
    return "recovered"
