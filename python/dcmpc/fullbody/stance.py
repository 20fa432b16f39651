"""What both full-body walks need from the scenario's footing: the walker (the straight walk of
``[gait]`` or the scenario's footstep plan, turning included) and the initial stance (both feet and
their headings), plus the small planar-rotation helpers the turning walk uses.

Continuous walking (``gait.walk_velocity``) is refused with a clear error: its steps are appended
online by the LIPFM loop (``WalkingSimulation``), which the full-body loops do not run.
"""
from __future__ import annotations

import math
from typing import Any, Tuple

import numpy as np

from .. import _core
from ..errors import ScenarioError


def make_walker(core: Any, controller: Any) -> Any:
    """``_core.Walker`` for the scenario's core parameters: its footstep plan when it has one."""
    if core.walk is not None:
        raise ScenarioError("gait.walk_velocity", "continuous walking is not available in the full-body walks "
                            "(give a footstep plan: [[gait.steps]] or gait.steps_file)")
    try:
        if core.plan is not None:
            return _core.Walker(core.robot, core.plan, core.settings, controller, len(core.plan.steps))
        return _core.Walker(core.robot, core.gait, core.settings, controller)
    except ValueError as exc:
        raise ScenarioError.from_message(str(exc)) from exc


def initial_stance(core: Any) -> Tuple[np.ndarray, float, np.ndarray, float, np.ndarray]:
    """(left foothold xy, left yaw, right foothold xy, right yaw, walk origin xy) [m, rad, world]."""
    if core.plan is not None:
        p = core.plan
        left, right = np.array(p.left_foot, dtype=float), np.array(p.right_foot, dtype=float)
        origin = np.array(p.origin, dtype=float)
        if not np.all(np.isfinite(origin)):
            origin = 0.5 * (left + right)
        return left, float(p.left_yaw), right, float(p.right_yaw), origin
    half = 0.5 * core.robot.pelvis_width
    o = np.array((core.gait.origin[0], core.gait.origin[1]), dtype=float)
    return o + (0.0, half), 0.0, o - (0.0, half), 0.0, o


def mean_heading(a: float, b: float) -> float:
    """The heading midway between a and b [rad] (as the C++ mean_yaw)."""
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def wrap(a: float) -> float:
    """a wrapped into (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def rot_z(yaw: float, out: np.ndarray = None) -> np.ndarray:
    """The 3x3 rotation about z by yaw [rad] (written into out when given)."""
    c, s = math.cos(yaw), math.sin(yaw)
    if out is None:
        out = np.eye(3)
    out[0, 0], out[0, 1], out[0, 2] = c, -s, 0.0
    out[1, 0], out[1, 1], out[1, 2] = s, c, 0.0
    out[2, 0], out[2, 1], out[2, 2] = 0.0, 0.0, 1.0
    return out


def rotate2(v: np.ndarray, yaw: float) -> np.ndarray:
    """R(yaw) v for a planar vector."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array((c * v[0] - s * v[1], s * v[0] + c * v[1]))
