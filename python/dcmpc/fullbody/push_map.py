"""``dcmpc fullbody map``: the max-push map of a full body (directions x push timings) on the Dask
sweep engine, beside the LIPFM's map with the same robot parameters, in one figure.

Every map point is two sweep points of the task ``fullbody_max_push`` (:func:`map_point`): the
largest recovered push of the full-body walk (``plant = "fullbody"``: G1/Talos under the torque QP,
:func:`dcmpc.fullbody.humanoid_walk.walk_humanoid`, or the Gazelle-like body,
:func:`dcmpc.fullbody.simulate.simulate_fullbody`) and of the LIPFM walk with the robot's derived
parameters and nominal gait (``plant = "lipfm"``; for gazelle-like the LIPFM defaults), both by
:func:`dcmpc.experiments.max_push.max_push` with the same search settings. The points run through
:func:`dcmpc.sweep.run_sweep`: each finished point is appended (fsynced) to ``DIR/map.jsonl`` at
once, ``--resume`` skips the points already there, progress is one line per finished point on
stderr. Then ``DIR/map.json`` (per map point: full body, LIPFM, ratio), ``DIR/map.md`` and
``DIR/map.png`` are written (atomically).

| setting     | unit | default          | range | meaning |
|-------------|------|------------------|-------|---------|
| robot       | -    | g1               | g1, talos, gazelle-like | the body |
| directions  | -    | +x, +y, -y       | +x -x +y -y (forward backward left right) | push directions |
| times       | s    | 0, 0.2, 0.4      | [0, 2] each | push start, s into the push step |
| step        | -    | 2                | [1, 50] integer | push step (as ``--push-step``) |
| steps       | -    | 4                | [1, 50] integer | ``gait.number_of_steps`` of the walk |
| duration    | s    | 0.05             | (0, 10] | push duration |
| resolution  | N    | 10               | (0, 1000] | force grid |
| start       | N    | 80               | (0, cap] | first force of the bracket |
| cap         | N    | 5000             | > 0 | largest force tried |
| controller  | -    | nmpc             | a controller type | the walk's controller |
| monotone_check | - | true             | bool | one walk more at max + 2 resolution |
"""
from __future__ import annotations

import math
import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

from ..errors import ScenarioError

RESULTS_FILE = "map.jsonl"
TASK = "fullbody_max_push"
DIRECTIONS: Dict[str, List[float]] = {"+x": [1.0, 0.0], "-x": [-1.0, 0.0], "+y": [0.0, 1.0], "-y": [0.0, -1.0]}
#: other names of the directions (the command line: an argument "-y" would read as a flag)
ALIASES = {"forward": "+x", "backward": "-x", "left": "+y", "right": "-y"}
DEFAULT_DIRECTIONS = ("+x", "+y", "-y")
DEFAULT_TIMES = (0.0, 0.2, 0.4)
ROBOTS = ("g1", "talos", "gazelle-like")
_SEARCH = ("direction", "step", "time_s", "duration", "resolution", "start", "cap", "check_monotone", "controller")


def map_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    """One sweep point: the max-push search of ``params["plant"]`` ("fullbody" | "lipfm") for
    ``params["robot"]`` with the point's search settings and ``overrides`` (the walk)."""
    from ..experiments.max_push import max_push

    robot, plant = params["robot"], params["plant"]
    ov: Dict[str, Any] = dict(params.get("overrides") or {})
    kwargs = {k: params[k] for k in _SEARCH if k in params}
    if plant == "lipfm":
        if robot != "gazelle-like":
            from .robot_parameters import robot_parameters

            ov = {**robot_parameters(robot).overrides(), **ov}
        out = max_push(None, ov, jobs=1, **kwargs)
    elif plant == "fullbody":
        if robot == "gazelle-like":
            from .simulate import simulate_fullbody

            def walk(sc):
                return simulate_fullbody(sc, robot="gazelle-like")
        else:
            from .humanoid_walk import walk_humanoid

            def walk(sc):
                return walk_humanoid(robot, sc)
        out = max_push(None, ov, jobs=1, simulate_fn=walk, **kwargs)
    else:
        raise ScenarioError("plant", f"must be fullbody or lipfm, got {plant!r}")
    out.pop("scenario_file", None)
    out.pop("jobs", None)
    return {"plant": plant, "robot": robot, **out}


def direction_names(items: Sequence[str]) -> List[str]:
    """The directions' names from names, aliases (forward, backward, left, right) or comma lists
    ("+x,-y"), in order, without repeats."""
    out: List[str] = []
    for item in items:
        for part in str(item).split(","):
            name = ALIASES.get(part.strip(), part.strip())
            if name and name not in out:
                out.append(name)
    return out


def _check(robot: str, directions: Sequence[str], times: Sequence[float], step: int, steps: int) -> None:
    if robot not in ROBOTS:
        raise ScenarioError("fullbody.robot", f"must be one of {', '.join(ROBOTS)}, got {robot!r}")
    if not directions:
        raise ScenarioError("map.directions", "must name at least one direction")
    for d in directions:
        if d not in DIRECTIONS:
            raise ScenarioError("map.directions", f"must be among {', '.join(DIRECTIONS)} (or "
                                f"{', '.join(ALIASES)}), got {d!r}")
    if not times:
        raise ScenarioError("map.times", "must give at least one push time")
    for t in times:
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t) or not 0.0 <= t <= 2.0:
            raise ScenarioError("map.times", f"each must be a number in [0, 2] s, got {t!r}")
    for key, v in (("push.step", step), ("gait.number_of_steps", steps)):
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 50:
            raise ScenarioError(key, f"must be an integer in [1, 50], got {v!r}")


def map_points(robot: str = "g1", directions: Sequence[str] = DEFAULT_DIRECTIONS,
               times: Sequence[float] = DEFAULT_TIMES, *, step: int = 2, steps: int = 4, duration: float = 0.05,
               resolution: float = 10.0, start: float = 80.0, cap: float = 5000.0, controller: str = "nmpc",
               check_monotone: bool = True) -> list:
    """The sweep points of the map: per (direction, time) the full-body point, then the LIPFM one."""
    from ..sweep import Point

    from ..experiments.max_push import CAP, DURATION, RESOLUTION, START
    from ..scenario import load_scenario

    directions = direction_names(directions)
    _check(robot, directions, times, step, steps)
    resolution = RESOLUTION.parse(resolution, "max_push.resolution")
    start = START.parse(start, "max_push.start")
    cap = CAP.parse(cap, "max_push.cap")
    if cap < start:
        raise ScenarioError("max_push.cap", f"must be at least max_push.start ({start:g} N), got {cap:g}")
    duration = DURATION.parse(duration, "push.duration")
    # the walk itself (controller, steps, push step) is checked here, before any point runs
    load_scenario(None, {"controller.type": controller, "gait.number_of_steps": steps, "push.step": step,
                         "push.duration": duration})
    pts = []
    for d in directions:
        for t in times:
            for plant in ("fullbody", "lipfm"):
                params = {"plant": plant, "robot": robot, "controller": controller, "direction": DIRECTIONS[d],
                          "step": step, "time_s": float(t), "duration": float(duration),
                          "resolution": float(resolution), "start": float(start), "cap": float(cap),
                          "check_monotone": bool(check_monotone),
                          "overrides": {"gait.number_of_steps": steps}}
                pts.append(Point(TASK, params, label=f"{robot} {plant} {d} t={float(t):g}"))
    return pts


def _direction_name(vec) -> str:
    for name, v in DIRECTIONS.items():
        if list(v) == [float(x) for x in vec]:
            return name
    return str(list(vec))


def summarise(points, records: Mapping[str, Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Per map point (direction, time): the full body's and the LIPFM's max push and their ratio
    (None where a point has not finished)."""
    cells: Dict[tuple, Dict[str, Any]] = {}
    for p in points:
        key = (_direction_name(p.params["direction"]), p.params["time_s"])
        cell = cells.setdefault(key, {"direction": key[0], "time_s": key[1], "fullbody": None, "lipfm": None})
        rec = records.get(p.id)
        if rec is not None:
            r = rec["result"]
            cell[p.params["plant"]] = {"max_force_N": r["max_force_N"], "capped": r["capped"],
                                       "first_failing_force_N": r["first_failing_force_N"],
                                       "monotone_check": r["monotone_check"], "evaluations": r["evaluations"],
                                       "trace": r["trace"]}
    out = []
    for cell in cells.values():
        fb, lf = cell["fullbody"], cell["lipfm"]
        cell["ratio"] = (fb["max_force_N"] / lf["max_force_N"]) if fb and lf and lf["max_force_N"] > 0 else None
        out.append(cell)
    return out


def markdown(summary: Dict[str, Any]) -> str:
    cells = summary["cells"]
    times = sorted({c["time_s"] for c in cells})
    dirs = list(dict.fromkeys(c["direction"] for c in cells))
    by = {(c["direction"], c["time_s"]): c for c in cells}

    def text(c) -> str:
        if c is None:
            return "–"
        fb, lf = c["fullbody"], c["lipfm"]
        f = ("≥ " if fb and fb["capped"] else "") + (f"{fb['max_force_N']:.0f}" if fb else "–")
        li = ("≥ " if lf and lf["capped"] else "") + (f"{lf['max_force_N']:.0f}" if lf else "–")
        ratio = f" ({100 * c['ratio']:.0f} %)" if c["ratio"] is not None else ""
        mono = " *" if fb and fb["monotone_check"] and not fb["monotone_check"]["passed"] else ""
        return f"{f} / {li} N{ratio}{mono}"

    lines = [f"# Max push map, {summary['robot']}: full body / LIPFM (same robot parameters)", "",
             f"Push {summary['duration_s']:g} s at step {summary['step']} of a {summary['steps']}-step walk, "
             f"controller {summary['controller']}, {summary['resolution_N']:g} N grid; "
             "\"*\": the monotone check found a larger recovered force; \"≥\": the cap was recovered; "
             "\"–\": not finished.", "",
             "| t [s] | " + " | ".join(dirs) + " |", "|---|" + "---|" * len(dirs)]
    for t in times:
        lines.append(f"| {t:g} | " + " | ".join(text(by.get((d, t))) for d in dirs) + " |")
    lines += ["", f"Points: {summary['points']} ({summary['computed']} computed, {summary['resumed']} resumed, "
              f"{len(summary['failed_points'])} failed)."]
    return "\n".join(lines) + "\n"


def fullbody_map(out_dir: str, robot: str = "g1", directions: Sequence[str] = DEFAULT_DIRECTIONS,
                 times: Sequence[float] = DEFAULT_TIMES, *, workers: Optional[int] = None,
                 scheduler: Optional[str] = None, resume: bool = False, figure: bool = True,
                 progress: Optional[Callable[[str], None]] = None, **search: Any) -> Dict[str, Any]:
    """Run the map into ``out_dir`` (see the module docstring); returns the summary dict (also
    ``DIR/map.json``). ``search``: step, steps, duration, resolution, start, cap, controller,
    check_monotone (as :func:`map_points`)."""
    from ..atomic import atomic_open, write_json
    from ..outdir import check_out_dir, make_out_dir
    from ..sweep import Backend, folder_lock, run_sweep

    out_dir = check_out_dir(out_dir)
    points = map_points(robot, directions, times, **search)  # bad settings fail before anything is written
    say = progress or (lambda line: None)
    with Backend(workers, scheduler) as backend:  # a scheduler is reached (or refused) before anything is written
        make_out_dir(out_dir)
        with folder_lock(out_dir):
            say(f"fullbody map: {robot}, {len(points) // 2} map points x (full body, LIPFM) -> "
                f"{os.path.join(out_dir, RESULTS_FILE)}")
            res = run_sweep(points, os.path.join(out_dir, RESULTS_FILE), backend=backend, resume=resume,
                            progress=say, describe=_describe)
            p0 = points[0].params
            summary = {"robot": robot, "step": p0["step"], "steps": p0["overrides"]["gait.number_of_steps"],
                       "duration_s": p0["duration"], "resolution_N": p0["resolution"], "controller": p0["controller"],
                       "cells": summarise(points, res.records), "points": len(res.order), "computed": res.computed,
                       "resumed": res.skipped, "failed_points": list(res.failed), "wall_time_s": res.wall_time_s,
                       "results_file": RESULTS_FILE}
            write_json(os.path.join(out_dir, "map.json"), summary)
            with atomic_open(os.path.join(out_dir, "map.md"), "w") as f:
                f.write(markdown(summary))
            if figure:
                from ..plots import save
                from ..plots.fullbody_map import fullbody_map_figure

                summary["figure"] = save(fullbody_map_figure(summary), os.path.join(out_dir, "map.png"))
    return summary


def _describe(point, result: Dict[str, Any]) -> str:
    f = result.get("max_force_N")
    return f"{point.label}: {f:.0f} N" + (" (capped)" if result.get("capped") else "")
