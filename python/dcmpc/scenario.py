"""Scenarios: TOML (or dict) -> validated, resolved parameters -> ``dcmpc._core`` objects.

A scenario file has the tables ``[robot]`` (+ ``[robot.torso]``), ``[gait]``, ``[push]``,
``[controller]`` and ``[simulation]``; every table and key is optional (defaults:
:mod:`dcmpc.schema`, controller keys: :mod:`dcmpc.controllers`). Example::

    [gait]
    number_of_steps = 8
    origin = [1.0, 0.5]          # m, places the whole walk anywhere in the world

    [push]
    force = [200.0, 0.0]         # N
    step = 2                     # "the 2nd step" (step 0 = the half step)
    time = 0.0                   # s since that step began
    duration = 0.05              # s
    # profile = "push.csv"       # instead of force/duration; relative to this file

    [controller]
    type = "ankle"
    law = "deadbeat"

A controller type may bring a preset (``type = "nmpc"``, ``preset = "point-foot"``): the preset's
``[robot]``/``[controller]``/``[simulation]`` values sit between the built-in defaults and this
file (defaults < preset < scenario file < overrides such as CLI flags).

Every value is checked in Python before it reaches C++ (:mod:`dcmpc.fields`): unknown keys
(with a suggestion), wrong types, NaN/inf and out-of-range values raise
:class:`~dcmpc.errors.ScenarioError` with a one-line message naming the key, range and unit.
"""
from __future__ import annotations

import copy
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Union

import numpy as np

from . import _core
from . import controllers
from . import footsteps
from .errors import ScenarioError
from .fields import fmt_number, type_name, unknown_key_error
from .input_limits import MAX_NESTING, MAX_TOML_BYTES, check_nesting, read_regular_file, shorten
from .profile import ForceProfile, read_profile
from .schema import (DEFAULT_CONTROLLER, FAULTS, FOOTSTEP, GAIT, LOG_CHANNELS_ESTIMATE, MAX_LOG_BYTES,
                     MAX_TICK_PREVIEW_PRODUCT, MIN_DOUBLE_SUPPORT, PUSH, ROBOT, SIMULATION, SOLVER_FAULT_CONTROLLERS, TABLE_ORDER, TABLES)
from .schema import FULLBODY

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

Source = Union[None, "Scenario", Mapping[str, Any], str, "os.PathLike[str]"]


class CoreParameters(NamedTuple):
    """The C++ parameter objects of a scenario (fresh copies on every call)."""

    robot: _core.RobotParameters
    gait: _core.GaitParameters
    pushes: List[_core.PushParameters]  # empty: no push
    settings: _core.LoopSettings
    plan: Optional[_core.FootstepPlanData] = None  # when the gait gives footsteps (or gait.double_support)
    walk: Optional[_core.ContinuousWalk] = None  # when the gait gives gait.walk_velocity


@dataclass(frozen=True)
class Scenario:
    """A validated scenario with every default filled in. Build one with :func:`load_scenario`.

    Attributes:
        robot, gait, push, controller, simulation: validated tables (plain values; vectors as
            tuples; ``push["profile"]`` is an absolute path when set).
        source: the TOML file it came from, if any.
        profile: the loaded force profile when ``push.profile`` is set.
        faults: the validated ``[faults]`` table when it asks for any fault, else None (no
            fault injection).
        raw: the tables as given (after overrides, before the controller's preset was merged in);
            :meth:`replace` starts from them, so changing ``controller.preset`` takes the new
            preset's values. Not part of equality.
    """

    robot: Dict[str, Any]
    gait: Dict[str, Any]
    push: Dict[str, Any]
    controller: Dict[str, Any]
    simulation: Dict[str, Any]
    source: Optional[str] = None
    profile: Optional[ForceProfile] = None
    raw: Optional[Dict[str, Any]] = field(default=None, compare=False, repr=False)
    faults: Optional[Dict[str, Any]] = None
    fullbody: Optional[Dict[str, Any]] = None  # [fullbody] when it names a body other than the default

    @property
    def fullbody_robot(self) -> str:
        """``[fullbody] robot``: the body of the full-body commands ("gazelle-like", "g1", "talos")."""
        return self.fullbody["robot"] if self.fullbody is not None else FULLBODY.fields["robot"].default

    def to_dict(self) -> Dict[str, Any]:
        """The scenario as resolved: plain TOML/JSON data; ``load_scenario(s.to_dict()) == s``."""
        out = {
            "robot": ROBOT.to_plain(self.robot),
            "gait": {k: v for k, v in GAIT.to_plain(self.gait).items()
                     if not (k == "steps" and "steps_file" in self.gait)},  # the file holds them
            "push": PUSH.to_plain(self.push),
            "controller": controllers.to_plain(self.controller),
            "simulation": SIMULATION.to_plain(self.simulation),
        }
        if self.faults is not None:
            out["faults"] = FAULTS.to_plain(self.faults)
        if self.fullbody is not None:
            out["fullbody"] = FULLBODY.to_plain(self.fullbody)
        return out

    def replace(self, overrides: Mapping[str, Any]) -> "Scenario":
        """A new scenario with dotted-key overrides (``{"push.force": [100, 0]}``), re-validated
        (from :attr:`raw`, so a changed ``controller.preset`` brings its own values)."""
        return load_scenario(self, overrides)

    def nominal_impulse(self) -> tuple:
        """The push's nominal impulse [N s] (x, y): force x duration for a rectangular push (what
        the paper quotes: 470 N x 0.05 s = 23.5 N s), the profile's trapezoidal integral for a
        profile; (0, 0) without a push. The plant receives ``applied_impulse_Ns`` (the summary):
        a rectangular push acts for floor(duration / tick) + 1 ticks, as in the released code."""
        if self.profile is not None:
            return tuple(float(v) for v in self.profile.impulse())
        if not self.has_push():
            return (0.0, 0.0)
        fx, fy = self.push["force"]
        return (float(fx) * self.push["duration"], float(fy) * self.push["duration"])

    def has_push(self) -> bool:
        """False when the push cannot apply any force (zero force or zero duration)."""
        if self.profile is not None:
            return any(x or y for x, y in zip(self.profile.fx, self.profile.fy))
        return self.push["duration"] > 0.0 and any(self.push["force"])

    def core_parameters(self) -> CoreParameters:
        """Fresh ``_core`` parameter objects for :class:`dcmpc._core.WalkingSimulation`."""
        r = _core.RobotParameters()
        for k in ROBOT.fields:
            setattr(r, k, self.robot[k])
        torso = _core.TorsoLimits()
        for k, value in self.robot["torso"].items():  # Vec2 fields -> numpy (the bindings reject lists)
            setattr(torso, k, np.array(value, dtype=float) if isinstance(value, tuple) else value)
        r.torso = torso

        g = _core.GaitParameters()
        g.number_of_steps = self.gait["number_of_steps"]
        g.step_length = self.gait["step_length"]
        g.step_width = self.gait["step_width"]
        g.step_duration = self.gait["step_duration"]
        g.first_swing_left = self.gait["first_swing"] == "left"
        g.origin = np.array(self.gait["origin"], dtype=float)

        pushes = []
        if self.has_push():
            p = _core.PushParameters()
            p.step = self.push["step"]
            if self.push.get("at") is not None:
                p.start_time = self.push["at"]
            p.time_in_phase = self.push["time"]
            if self.profile is not None:
                p.profile_time = list(self.profile.time)
                p.profile_fx = list(self.profile.fx)
                p.profile_fy = list(self.profile.fy)
            else:
                p.force = np.array(self.push["force"], dtype=float)
                p.duration = self.push["duration"]
            pushes.append(p)

        s = _core.LoopSettings()
        for k, v in self.simulation.items():
            setattr(s, k, v)
        plan = footsteps.plan_data(self.gait, self.robot["pelvis_width"]) if self.gait.get("steps") else None
        if plan is None and self.gait.get("double_support", 0.0) > 0.0 and self.gait.get("walk_velocity") is None:
            # the straight walk, as a plan (continuous walking carries its double support itself)
            plan = _core.straight_walk(g, self.robot["pelvis_width"])
            plan.double_support = self.gait["double_support"]
        walk = None
        if self.gait.get("walk_velocity") is not None:
            walk = _core.ContinuousWalk()
            c = _core.VelocityCommand()
            c.vx, c.vy, c.yaw_rate = self.gait["walk_velocity"]
            walk.command = c
            walk.stop_time = self.gait["walk_duration"]
            walk.double_support = self.gait.get("double_support", 0.0)
        return CoreParameters(r, g, pushes, s, plan, walk)

    def fault_settings(self):
        """The ``_core.FaultSettings`` of ``[faults]``, or None when no fault is asked for."""
        if self.faults is None:
            return None
        f = _core.FaultSettings()
        for k, v in self.faults.items():
            if k == "measurement":
                v = getattr(_core.MeasurementFault, v)
            elif k == "solver":
                v = getattr(_core.InjectedSolverFault, v)
            elif isinstance(v, tuple):
                v = np.array(v, dtype=float)
            setattr(f, k, v)
        return f

    def build_controller(self, core: Optional[CoreParameters] = None) -> _core.Controller:
        """The compiled controller of ``[controller]`` (via the registry in dcmpc.controllers)."""
        core = core or self.core_parameters()
        return controllers.build(self.controller, controllers.BuildContext(core.robot, core.gait, core.settings))


# ---------------------------------------------------------------------------------------------


def read_toml(path: Union[str, "os.PathLike[str]"]) -> dict:
    """Parse a TOML file; a missing, unreadable, oversized, non-regular, too deeply nested or
    malformed file raises ScenarioError naming the file (limits: :mod:`dcmpc.input_limits`)."""
    path = os.fspath(path)
    data = read_regular_file(path, "scenario", MAX_TOML_BYTES, "TOML file")
    shown = shorten(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError("scenario", f"cannot read {shown}: not UTF-8 text ({exc.reason} at byte "
                            f"{exc.start})") from None
    try:
        raw = tomllib.loads(text[1:] if text.startswith("\ufeff") else text)  # a UTF-8 byte-order mark is allowed
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(shown, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(shown, f"invalid TOML: nested more than {MAX_NESTING} tables/arrays deep") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits (int() refuses to parse it)
        raise ScenarioError(shown, f"invalid TOML: {shorten(exc, 120)}") from None
    check_nesting(raw, shown)
    return raw


def load_scenario(source: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
                  base_dir: Optional[str] = None) -> Scenario:
    """Validate a scenario and fill in every default.

    Args:
        source: None (all defaults), a TOML file path, a dict of tables
            (``{"gait": {"origin": [1.0, 0.5]}}``) or a :class:`Scenario`.
        overrides: dotted keys applied on top of ``source`` (what the CLI flags do), e.g.
            ``{"push.force": [100, 0], "controller.type": "none"}``. Changing ``controller.type``
            drops the source's other controller keys; setting ``push.force``/``push.duration``
            drops a ``push.profile`` of the source and vice versa. An override's profile path is
            relative to the current directory.
        base_dir: directory a relative ``push.profile`` of a dict source is relative to
            (default: current directory; for TOML files: the file's directory).

    Raises:
        ScenarioError: on any invalid input (one-line message naming the key and range).
    """
    path = None
    if isinstance(source, Scenario):
        raw, path = copy.deepcopy(source.raw) if source.raw is not None else source.to_dict(), source.source
        base_dir = base_dir or (os.path.dirname(path) if path else None)
    elif source is None:
        raw = {}
    elif isinstance(source, Mapping):
        check_nesting(source, "scenario")
        raw = copy.deepcopy(dict(source))
    elif isinstance(source, (str, os.PathLike)):
        path = os.path.abspath(os.fspath(source))
        raw = read_toml(path)
        base_dir = base_dir or os.path.dirname(path)
    else:
        raise ScenarioError("scenario", f"must be a TOML file path, a dict of tables or a Scenario, "
                            f"got {type(source).__name__}")
    check_nesting(dict(overrides or {}), "overrides")
    raw = apply_overrides(raw, overrides or {})
    return _validate(raw, base_dir or os.getcwd(), path)


def apply_overrides(raw: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict:
    """Raw tables with dotted-key overrides applied (validation happens afterwards)."""
    raw = copy.deepcopy(dict(raw))
    order = sorted(overrides, key=lambda k: k != "controller.type")  # type first: it may reset the table
    for dotted in order:
        value = overrides[dotted]
        table, _, key = str(dotted).partition(".")
        if table not in TABLE_ORDER:
            raise unknown_key_error(table, table, TABLE_ORDER, "table")
        if not key:
            raise ScenarioError(dotted, "override keys must be dotted, like 'push.force'")
        target = raw.setdefault(table, {})
        if not isinstance(target, dict):
            raise ScenarioError(table, f"must be a table, got {type_name(target)}")
        if dotted == "controller.type" and controllers.type_name_of(target, DEFAULT_CONTROLLER) != value:
            target.clear()
        elif dotted in ("push.force", "push.duration"):
            target.pop("profile", None)
        elif dotted == "push.profile":
            target.pop("force", None)
            target.pop("duration", None)
            if isinstance(value, (str, os.PathLike)):
                value = os.path.abspath(os.path.expanduser(os.fspath(value)))
        *parents, leaf = key.split(".")
        for p in parents:
            target = target.setdefault(p, {})
        target[leaf] = value
    return raw


def _validate(raw: Any, base_dir: str, path: Optional[str]) -> Scenario:
    if not isinstance(raw, Mapping):
        raise ScenarioError("scenario", f"must be a table of tables, got {type_name(raw)}")
    for name in raw:
        if name not in TABLE_ORDER:
            raise unknown_key_error(str(name), str(name), TABLE_ORDER, "table")
    given = copy.deepcopy(dict(raw))
    raw = merge_tables(controllers.underlay(raw, DEFAULT_CONTROLLER), raw)
    robot = ROBOT.parse(raw.get("robot"))
    _check_hip_lever(robot)
    gait = _parse_gait(raw.get("gait"), robot, base_dir)
    push, profile = _parse_push(raw.get("push"), gait, base_dir)
    controller = controllers.parse_table(raw.get("controller"), DEFAULT_CONTROLLER)
    simulation = _parse_simulation(raw.get("simulation"))
    faults = _parse_faults(raw.get("faults"), controller["type"])
    fullbody = FULLBODY.parse(raw.get("fullbody"))
    if fullbody == FULLBODY.parse(None):
        fullbody = None  # the default body: as a scenario without the table
    tables = {"robot": robot, "gait": gait, "push": push, "controller": controller, "simulation": simulation}
    entry = controllers.get(controller["type"])
    if entry.check:
        entry.check(controller, tables)
    _check_budget(gait, simulation)
    if "steps_file" in gait and isinstance(given.get("gait"), dict):
        given["gait"]["steps_file"] = gait["steps_file"]  # absolute, as for push.profile
    if profile is not None and isinstance(given.get("push"), dict):
        given["push"]["profile"] = profile.path  # absolute: replace() must not depend on base_dir
    return Scenario(robot, gait, push, controller, simulation, path, profile, given, faults, fullbody)


def _parse_gait(raw: Any, robot: dict, base_dir: str) -> dict:
    """[gait]: the straight-walk parameters, or a footstep plan ([[gait.steps]] or gait.steps_file, see
    dcmpc.footsteps) checked by the C++ plan validation (reachability, alternation, durations)."""
    gait = GAIT.parse(raw)
    if "walk_velocity" in gait and ("steps" in gait or "steps_file" in gait):
        raise ScenarioError("gait.walk_velocity", "cannot be combined with a footstep plan ([[gait.steps]], "
                            "gait.steps_file); remove one of them")
    if "walk_velocity" in gait:
        vx, vy, wz = gait["walk_velocity"]
        msg = _core.validate_velocity(_velocity(vx, vy, wz), gait["step_duration"])
        if msg:
            raise ScenarioError("gait.walk_velocity", msg.split(": ", 1)[1] if ": " in msg else msg)
    if "steps" in gait and "steps_file" in gait:
        raise ScenarioError("gait.steps_file", "cannot be combined with [[gait.steps]]; remove one of them")
    ds = gait["double_support"]
    if 0.0 < ds < MIN_DOUBLE_SUPPORT:
        raise ScenarioError("gait.double_support", f"must be 0 (none) or in [{MIN_DOUBLE_SUPPORT}, 5] s, got {ds}")
    if "steps_file" in gait:
        path = os.path.abspath(os.path.join(base_dir, os.path.expanduser(gait["steps_file"])))
        gait["steps"] = footsteps.read_steps_csv(path, gait["step_duration"])
        gait["steps_file"] = path
    for i, st in enumerate(gait.get("steps", ())):
        for k in ("foot", "position"):
            if k not in st:
                raise ScenarioError(f"gait.steps[{i}].{k}", f"is required ({FOOTSTEP.fields[k].doc})")
    if "steps" in gait:
        gait["steps"] = tuple(dict(st, duration=st.get("duration") or gait["step_duration"]) for st in gait["steps"])
        footsteps.check_plan(gait, robot["pelvis_width"])
    return gait


def _velocity(vx: float, vy: float, wz: float) -> Any:
    c = _core.VelocityCommand()
    c.vx, c.vy, c.yaw_rate = vx, vy, wz
    return c


def _check_hip_lever(robot: dict) -> None:
    """The CMP shift per hip acceleration, J / (m g), is at most 1 m per rad/s^2 (a physical robot is
    near 0.005; larger values make every hip command a metre-scale CMP jump)."""
    for axis in ("roll", "pitch"):
        lever = robot[f"inertia_{axis}"] / (robot["mass"] * robot["gravity"])
        if lever > 1.0:
            raise ScenarioError(f"robot.inertia_{axis}", f"inertia_{axis} / (mass gravity) (the CMP shift per "
                                f"rad/s^2 of hip acceleration) must be in [0, 1] m s^2/rad, got {fmt_number(lever)}")


def merge_tables(below: Mapping[str, Any], above: Mapping[str, Any]) -> dict:
    """Raw tables ``above`` laid over ``below`` (nested tables merged key by key; ``above`` wins)."""
    out = copy.deepcopy(dict(below))
    for k, v in above.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge_tables(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


_PUSH_NOTES = {
    "push.step": " (a step of the walk: 0 = the half step, gait.number_of_steps = the last step)",
    "push.time": " (time since the step began, below gait.step_duration)",
}


def _parse_push(raw: Any, gait: dict, base_dir: str):
    if isinstance(raw, Mapping) and "profile" in raw:
        for k in ("force", "duration"):
            if k in raw:
                raise ScenarioError("push.profile", f"cannot be combined with push.{k} (a profile replaces the "
                                    "rectangular force/duration push); remove one of them")
    n, period = gait["number_of_steps"], gait["step_duration"]
    steps = gait.get("steps")
    if steps:  # a plan: its steps, each with its own duration
        n, period = len(steps) - 1, max(st["duration"] for st in steps)
    if gait.get("walk_velocity") is not None:  # continuous walking: the steps until the stop
        n = int(gait["walk_duration"] / period) + 1
    try:
        push = PUSH.parse(raw, bounds={"step": {"hi": n}, "time": {"hi": period}})
    except ScenarioError as exc:
        if exc.key in _PUSH_NOTES:
            raise ScenarioError(exc.key, exc.reason + _PUSH_NOTES[exc.key]) from None
        raise
    if steps and push["time"] >= steps[push["step"]]["duration"]:
        raise ScenarioError("push.time", f"must be in [0, {fmt_number(steps[push['step']]['duration'])}) s (time since "
                            f"step {push['step']} began, below its duration), got {push['time']!r}")
    profile = None
    if "profile" in push:
        profile = read_profile(os.path.join(base_dir, os.path.expanduser(push["profile"])))
        push["profile"] = profile.path
        del push["force"], push["duration"]
    return push, profile


def _parse_simulation(raw: Any) -> dict:
    sim = SIMULATION.parse(raw)
    tick = sim["tick"]
    period = sim["control_period"]
    if period < tick - 1e-12:
        raise ScenarioError("simulation.control_period", f"must be in [tick, 0.05] s = [{fmt_number(tick)}, 0.05] s, "
                            f"got {period!r}")
    if abs(period / tick - round(period / tick)) > 1e-6:
        raise ScenarioError("simulation.control_period", f"must be a whole multiple of simulation.tick "
                            f"({fmt_number(tick)} s), got {period!r}")
    low = max(tick, sim["horizon_stage_time"])
    if sim["preview_time"] < low:
        raise ScenarioError("simulation.preview_time", f"must be in [{fmt_number(low)}, 10] s (at least simulation.tick "
                            f"and simulation.horizon_stage_time), got {sim['preview_time']!r}")
    return sim


def _parse_faults(raw: Any, controller_type: str) -> Optional[dict]:
    """The validated [faults] table, or None when it asks for no fault (no injector is built)."""
    faults = FAULTS.parse(raw)
    if faults["solver"] in ("qp_failure", "iteration_cap") and controller_type not in SOLVER_FAULT_CONTROLLERS:
        raise ScenarioError("faults.solver", f"{faults['solver']!r} needs a controller that solves a QP "
                            f"({', '.join(SOLVER_FAULT_CONTROLLERS)}), got controller.type = {controller_type!r}; "
                            "'overrun' works with every controller")
    active = ((faults["measurement"] != "none" and faults["measurement_duration"] > 0.0)
              or (faults["solver"] != "none" and faults["solver_duration"] > 0.0)
              or (faults["noise_duration"] > 0.0 and (any(faults["noise_std"]) or any(faults["bias"]))))
    return faults if active else None


def _check_budget(gait: dict, sim: dict) -> None:
    """Refuse walks that would take many minutes or gigabytes (see schema.MAX_*)."""
    phases = gait["number_of_steps"] + 3
    walk_time = phases * gait["step_duration"]
    if gait.get("walk_velocity") is not None:  # the plan runs about 3 s (preview, horizon, a step) ahead
        phases = int(gait["walk_duration"] / gait["step_duration"]) + 12
        walk_time = gait["walk_duration"] + 10 * gait["step_duration"]
    if gait.get("steps"):
        phases = len(gait["steps"]) + 2
        walk_time = sum(st["duration"] for st in gait["steps"]) + 2 * gait["step_duration"]
    ticks = math.ceil((walk_time + phases + 1.0) / sim["tick"]) + 2  # C++ log capacity
    samples = round(sim["preview_time"] / sim["tick"])
    log_bytes = ticks * LOG_CHANNELS_ESTIMATE * 8
    if ticks * samples > MAX_TICK_PREVIEW_PRODUCT or log_bytes > MAX_LOG_BYTES:
        raise ScenarioError("simulation.tick", f"too fine for this walk: up to {ticks:.3g} ticks x {samples} preview "
                            f"samples ({log_bytes / 1e9:.1f} GB of log); allowed: ticks x samples <= "
                            f"{fmt_number(MAX_TICK_PREVIEW_PRODUCT)} and <= {MAX_LOG_BYTES / 1e9:g} GB; use a larger "
                            "simulation.tick, a shorter simulation.preview_time or a shorter walk")
