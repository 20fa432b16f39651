"""Footstep plans as data: ``[[gait.steps]]`` tables or a CSV file (``gait.steps_file``), the
straight walk of ``[gait]``'s parameters, and generators of turning plans (arcs, a 90-degree turn,
a circle).

A plan is the initial stance (both feet at ``gait.origin`` +- ``robot.pelvis_width`` / 2 across the
heading ``gait.initial_yaw``) and a list of footsteps, each: the foot that lands (feet alternate),
where it lands ``position = [x, y]`` [m], its heading ``yaw`` [rad], the duration of the
single-support phase that places it [s] (default ``gait.step_duration``) and, optionally, the
double support before it lifts off ``double_support`` [s] (default ``gait.double_support``, 0:
none, as in the released walk; else in [0.05, 5] s; the first step follows the initial double
support and takes none). A double support is a phase of its own: both feet stand, the ZMP
reference waits at the centre between them, and the preview pattern and the NMPC's horizon follow
it (C++ footstep_plan.hpp). The C++ core checks
reachability in the support foot's frame (|forward| <= 1 m, 0 < lateral <= 2 m towards the swing
foot's side, |turn| <= pi/2 per step; footstep_plan.hpp) and every error names the step and the
field, e.g. ``gait.steps[3].position: step width ...``.

CSV: the header ``foot,x,y,yaw,duration`` or ``foot,x,y,yaw,duration,double_support`` (case and
spaces ignored; ``duration`` may be empty: gait.step_duration; ``double_support`` may be empty:
gait.double_support), one footstep per row; blank and ``#`` comment lines are skipped; rows are
numbered as in a spreadsheet (the header is row 1).
"""
from __future__ import annotations

import csv
import io
import math
import os
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple

from . import _core
from .errors import ScenarioError
from .fields import fmt_number
from .input_limits import MAX_CSV_BYTES, MAX_CSV_ROWS, read_regular_file, shorten
from .profile import NUMBER
from .schema import MAX_PLAN_STEPS, MIN_DOUBLE_SUPPORT

CSV_HEADER = ("foot", "x", "y", "yaw", "duration")
CSV_HEADER_DS = CSV_HEADER + ("double_support",)
KEY = "gait.steps_file"

Step = Dict[str, Any]  # {"foot": "left"|"right", "position": (x, y), "yaw": rad, "duration": s[, "double_support": s]}


def _cell(text: str, what: str, where: str) -> float:
    cell = text.strip()
    if not NUMBER.fullmatch(cell) or not math.isfinite(float(cell)):
        raise ScenarioError(KEY, f"{where}: {what} must be a finite number, got {shorten(cell)!r}")
    return float(cell)


def read_steps_csv(path: str, step_duration: float) -> Tuple[Step, ...]:
    """Read a CSV footstep plan (see the module doc); raises ScenarioError (key gait.steps_file)."""
    path = os.path.abspath(os.path.expanduser(path))
    data = read_regular_file(path, KEY, MAX_CSV_BYTES, "CSV file")
    shown = shorten(path)
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"), newline="")))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(KEY, f"cannot read {shown}: {exc}") from None
    if len(rows) > min(MAX_CSV_ROWS, MAX_PLAN_STEPS) + 1:
        raise ScenarioError(KEY, f"{shown}: {len(rows) - 1} steps below the header; a footstep plan may have at most "
                            f"{min(MAX_CSV_ROWS, MAX_PLAN_STEPS)} steps")
    numbered = [(i + 1, r) for i, r in enumerate(rows)
                if any(c.strip() for c in r) and not ",".join(r).lstrip().startswith("#")]
    if not numbered:
        raise ScenarioError(KEY, f"{shown}: empty file; expected the header foot,x,y,yaw,duration and a step per row")
    row_no, header = numbered[0]
    columns = tuple(c.strip().lower() for c in header)
    if columns not in (CSV_HEADER, CSV_HEADER_DS):
        raise ScenarioError(KEY, f"{shown} row {row_no}: header must be foot,x,y,yaw,duration (-, m, m, rad, s) or "
                            f"foot,x,y,yaw,duration,double_support (..., s), got {shorten(','.join(header))!r}")
    width = len(columns)
    if len(numbered) < 2:
        raise ScenarioError(KEY, f"{shown}: needs at least 1 step after the header")
    steps = []
    for row_no, row in numbered[1:]:
        where = f"{shown} row {row_no}"
        if len(row) != width:
            raise ScenarioError(KEY, f"{where}: expected {width} values {','.join(columns)}, got {len(row)}")
        foot = row[0].strip().lower()
        if foot not in ("left", "right"):
            raise ScenarioError(KEY, f"{where}: foot must be left or right, got {shorten(row[0].strip())!r}")
        x, y = _cell(row[1], "x", where), _cell(row[2], "y", where)
        yaw = _cell(row[3], "yaw", where)
        duration = step_duration if not row[4].strip() else _cell(row[4], "duration", where)
        if max(abs(x), abs(y)) > 1e6 or abs(yaw) > 1e3 or not 0.2 <= duration <= 5.0:
            raise ScenarioError(KEY, f"{where}: need |x|, |y| <= 1e6 m, |yaw| <= 1000 rad, duration in [0.2, 5] s")
        step: Step = {"foot": foot, "position": (x, y), "yaw": yaw, "duration": duration}
        if width == 6 and row[5].strip():
            ds = _cell(row[5], "double_support", where)
            if not (ds == 0.0 or MIN_DOUBLE_SUPPORT <= ds <= 5.0):
                raise ScenarioError(KEY, f"{where}: double_support must be 0 (none) or in [{MIN_DOUBLE_SUPPORT}, 5] s, "
                                    f"got {fmt_number(ds)}")
            step["double_support"] = ds
        steps.append(step)
    return tuple(steps)


def initial_feet(origin: Sequence[float], yaw: float, pelvis_width: float) -> Tuple[Tuple[float, float], ...]:
    """(left, right) at origin +- pelvis_width / 2 across the heading yaw."""
    ox, oy = float(origin[0]), float(origin[1])
    h = 0.5 * pelvis_width
    lx, ly = -math.sin(yaw) * h, math.cos(yaw) * h
    return (ox + lx, oy + ly), (ox - lx, oy - ly)


def plan_data(gait: Mapping[str, Any], pelvis_width: float) -> _core.FootstepPlanData:
    """The ``_core.FootstepPlanData`` of a validated gait table with steps (gait["steps"])."""
    import numpy as np

    d = _core.FootstepPlanData()
    left, right = initial_feet(gait["origin"], gait["initial_yaw"], pelvis_width)
    d.left_foot = np.array(left, dtype=float)
    d.right_foot = np.array(right, dtype=float)
    d.left_yaw = d.right_yaw = float(gait["initial_yaw"])
    d.origin = np.array(gait["origin"], dtype=float)
    d.initial_double_support = d.final_double_support = float(gait["step_duration"])
    d.double_support = float(gait.get("double_support", 0.0))
    d.steps = [footstep(s, gait["step_duration"]) for s in gait["steps"]]
    return d


def footstep(s: Mapping[str, Any], step_duration: float) -> _core.Footstep:
    """One ``_core.Footstep`` from a step dict."""
    import numpy as np

    f = _core.Footstep()
    f.foot = _core.Foot.left if s["foot"] == "left" else _core.Foot.right
    f.position = np.array(s["position"], dtype=float)
    f.yaw = float(s.get("yaw", 0.0))
    f.duration = float(s.get("duration") or step_duration)
    if s.get("double_support") is not None:  # else NaN: the plan's double_support
        f.double_support = float(s["double_support"])
    return f


def check_plan(gait: Mapping[str, Any], pelvis_width: float) -> None:
    """The C++ plan validation (reachability, alternation, ranges) as a ScenarioError."""
    msg = plan_data(gait, pelvis_width).validate()
    if msg:
        raise ScenarioError.from_message(msg)


# ---- generators --------------------------------------------------------------------------------


def turn_steps(angle: float = math.pi / 2, radius: float = 1.0, *, straight_before: int = 2, straight_after: int = 2,
               step_length: float = 0.15, step_width: float = 0.22, first: str = "left",
               duration: Optional[float] = None) -> List[Step]:
    """A walk that goes straight, turns by ``angle`` [rad] on an arc of ``radius`` [m] and goes
    straight again (step length ``step_length`` on the centre line)."""
    turning = max(1, int(math.ceil(abs(angle) * radius / step_length)))
    per_step = angle / turning
    return _piecewise([(straight_before, 0.0), (turning, per_step), (straight_after, 0.0)], step_length,
                      step_width, first, duration)


def circle_steps(radius: float = 1.0, *, laps: float = 1.0, step_length: float = 0.15, step_width: float = 0.22,
                 first: str = "left", duration: Optional[float] = None) -> List[Step]:
    """A walk around a circle of ``radius`` [m] (centre line; to the left), ``laps`` times."""
    n = max(3, int(math.ceil(2.0 * math.pi * radius * laps / step_length)))
    per_step = 2.0 * math.pi * laps / (n - 1)  # the first and the last step are half steps
    return _piecewise([(n, per_step)], 2.0 * radius * math.sin(0.5 * per_step), step_width, first, duration)


def _piecewise(segments: Iterable[Tuple[int, float]], step_length: float, step_width: float, first: str,
               duration: Optional[float]) -> List[Step]:
    """Steps over segments of (number of steps, turn per step): the first and the last of them are half
    steps (half the advance and turn, as in the straight walk), then a closing step beside the last."""
    turns = [t for n, t in segments for _ in range(n)]
    steps: List[Step] = []
    cx = cy = heading = 0.0
    foot = first
    for k in range(len(turns) + 1):
        if k < len(turns):
            frac = 0.5 if k in (0, len(turns) - 1) else 1.0  # half steps at both ends, as the straight walk
            dpsi = turns[k] * frac
            mid = heading + 0.5 * dpsi
            cx += step_length * frac * math.cos(mid)
            cy += step_length * frac * math.sin(mid)
            heading += dpsi
        side = 1.0 if foot == "left" else -1.0
        s: Step = {"foot": foot, "position": (cx - side * 0.5 * step_width * math.sin(heading),
                                              cy + side * 0.5 * step_width * math.cos(heading)), "yaw": heading}
        if duration is not None:
            s["duration"] = duration
        steps.append(s)
        foot = "right" if foot == "left" else "left"
    return steps


def velocity_steps(vx: float, vy: float = 0.0, yaw_rate: float = 0.0, *, step_duration: float = 0.7,
                   step_width: float = 0.22, origin: Sequence[float] = (0.0, 0.0), yaw: float = 0.0,
                   first: str = "left", pelvis_width: float = 0.22) -> Iterator[Step]:
    """Footsteps of a velocity command (C++ VelocityFootstepGenerator, the steps continuous walking
    appends), endlessly from the stance at ``origin`` with heading ``yaw``: take as many as needed
    (``itertools.islice``) and end with :func:`stop_step`. vx, vy [m/s], yaw_rate [rad/s]."""
    import numpy as np

    gen = _core.VelocityFootstepGenerator(step_duration, step_width)
    cmd = _core.VelocityCommand()
    cmd.vx, cmd.vy, cmd.yaw_rate = vx, vy, yaw_rate
    msg = _core.validate_velocity(cmd, step_duration)
    if msg:
        raise ScenarioError.from_message(msg)
    left, right = initial_feet(origin, yaw, pelvis_width)
    feet = {"left": (np.array(left), yaw), "right": (np.array(right), yaw)}
    swing = first
    while True:
        support = "right" if swing == "left" else "left"
        pos, heading = feet[support]
        s = gen.next(_core.Foot.left if swing == "left" else _core.Foot.right, pos, heading, cmd)
        feet[swing] = (np.array(s.position), s.yaw)
        yield {"foot": swing, "position": (float(s.position[0]), float(s.position[1])), "yaw": float(s.yaw),
               "duration": float(s.duration)}
        swing = support


def stop_step(last: Step, step_width: float = 0.22) -> Step:
    """The step after ``last`` that stops: the other foot lands beside it (step_width apart)."""
    side = 1.0 if last["foot"] == "right" else -1.0  # the foot that lands now is on this side of `last`
    yaw = last["yaw"]
    x, y = last["position"]
    return {"foot": "left" if last["foot"] == "right" else "right",
            "position": (x - side * step_width * math.sin(yaw), y + side * step_width * math.cos(yaw)), "yaw": yaw,
            "duration": last.get("duration", 0.7)}
