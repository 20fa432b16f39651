"""Point functions a sweep can run, by name. Each takes the point's ``params`` (a JSON dict) and
returns a JSON-ready dict that depends on the params only (no wall times: :func:`run_point` moves
``wall_time_s`` and a task's ``_timing`` dict into the timing record), so results are identical whichever worker ran them.

| task        | params (all optional but the ones named)                  | result                |
|-------------|-----------------------------------------------------------|-----------------------|
| max_push    | controller, preset, variant, disable, direction, step,    | dcmpc max-push's dict |
|             | time_s, duration, resolution, start, cap, overrides       |                       |
| ceiling     | preset, direction, step, time_s, duration, overrides, ... | the ceiling's dict    |
| attribution | force (N), direction, step, time_s, duration, controller, | recovered, attribution|
|             | preset, variant, disable, overrides, window_s             | shares (per strategy) |
| walk        | controller, force, direction, overrides, ...              | the walk's summary    |
| soak        | run, seed, controller, force, step, time_s, duration, ... | promise checks        |
| fullbody_max_push | plant (fullbody, lipfm), robot, and max_push's      | max-push's dict + plant, robot |
"""
from __future__ import annotations

import importlib
import os
import socket
import time
from typing import Any, Callable, Dict, Mapping, Tuple

from ..fields import unit_vector

TASKS: Dict[str, str] = {
    "max_push": "dcmpc.sweep.tasks:max_push_point",
    "ceiling": "dcmpc.sweep.tasks:ceiling_point",
    "attribution": "dcmpc.sweep.tasks:attribution_point",
    "walk": "dcmpc.sweep.tasks:walk_point",
    "soak": "dcmpc.experiments.soak:soak_point",
    "fullbody_max_push": "dcmpc.fullbody.push_map:map_point",
}


def resolve(task: str) -> Callable[[Mapping[str, Any]], Dict[str, Any]]:
    """The function of a task name (or of a ``"module:function"`` string)."""
    target = TASKS.get(task, task)
    if ":" not in target:
        raise KeyError(f"unknown sweep task {task!r} (one of: {', '.join(TASKS)})")
    module, name = target.split(":", 1)
    return getattr(importlib.import_module(module), name)


def run_point(task: str, params: Mapping[str, Any]) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """(result, timing) of one point; what a worker executes."""
    start = time.perf_counter()
    result = dict(resolve(task)(params))
    wall = time.perf_counter() - start
    timing = {"wall_time_s": wall, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    inner = result.pop("wall_time_s", None)
    if inner is not None:
        timing["task_wall_time_s"] = inner
    timing.update(result.pop("_timing", {}))  # a task's own measured times (never part of the result)
    return result, timing


_SEARCH_KEYS = ("controller", "preset", "variant", "disable", "direction", "step", "time_s", "duration",
                "resolution", "start", "cap")


def max_push_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    from ..experiments.max_push import max_push
    kwargs = {k: params[k] for k in _SEARCH_KEYS if k in params}
    return max_push(None, params.get("overrides"), jobs=1, **kwargs)


def ceiling_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    from ..experiments.ceiling import ceiling_max_push
    kwargs = {k: v for k, v in params.items() if k != "overrides"}
    return ceiling_max_push(None, params.get("overrides"), **kwargs)


def push_overrides(params: Mapping[str, Any]) -> Dict[str, Any]:
    """Dotted scenario overrides of a point's params: ``overrides`` plus controller, preset, variant,
    disable, step, time_s, duration, and ``force`` ([fx, fy] N, or a magnitude along ``direction``)."""
    ov: Dict[str, Any] = dict(params.get("overrides") or {})
    for key, name in (("controller.type", "controller"), ("controller.preset", "preset"),
                      ("controller.variant", "variant"), ("controller.disable", "disable"),
                      ("push.step", "step"), ("push.time", "time_s"), ("push.duration", "duration")):
        if name in params:
            ov[key] = params[name]
    if "force" in params and isinstance(params["force"], (list, tuple)):
        ov["push.force"] = list(params["force"])
    elif "force" in params:
        dx, dy = unit_vector(tuple(params.get("direction", (1.0, 0.0))), "direction")
        ov["push.force"] = [params["force"] * dx, params["force"] * dy]
    return ov


def attribution_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    from ..experiments.attribution import attribute
    from ..simulation import simulate
    result = simulate(None, push_overrides(params))
    kwargs = {"window_s": params["window_s"]} if "window_s" in params else {}
    return {"recovered": result.recovered, "attribution": attribute(result, **kwargs)}


_MEASURED = ("wall_time_s", "real_time_factor", "solve_time_us", "max_solve_time_us")


def walk_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    from ..simulation import simulate
    summary = simulate(None, push_overrides(params)).summary()
    measured = {k: summary.pop(k) for k in _MEASURED if k in summary}
    return {"recovered": summary["recovered"], "summary": summary, "_timing": measured}
