"""The live loop without a window: continuous walking from a velocity command, pushes, a controller
switch at the next touchdown, stop/start, fall and reset. ``LiveSession.tick()`` advances one control
tick (1 ms) in simulated time; the viewer (viewer.py) and the headless run (headless.py) call it.

Continuous walking: as ``WalkingSimulation``'s continuous walk (walking_loop.cpp), the plan is kept at
least one lookahead (preview time + the largest horizon + one step) ahead by appending the steps of the
``VelocityFootstepGenerator`` (each from the planned landing of the step before); a new velocity command
applies to the steps appended from then on. Stop: the next step not begun becomes the step beside the
support foot; after the final double support the robot stands under a DCM hold (CMP = centre +
(1 + k/omega) (DCM - centre), clipped to the box of both feet). Start from standing: a new walk (Walker)
from the feet where they stand. The controllers (nmpc, baseline, ankle) sit behind one
``_core.SwitchingController``; a switch asked for takes effect at the next touchdown (support change).

| parameter      | unit  | default | range          | meaning                                         |
|----------------|-------|---------|----------------|-------------------------------------------------|
| velocity       | m/s, m/s, rad/s | (0.2, 0, 0) | the generator's ranges | the walk command (vx, vy, yaw rate) |
| step_capacity  | -     | 2000    | [10, 100000]   | steps one walk holds (then it stops)            |
| stand_gain     | 1/s   | 3       | (0, 20]        | k of the standing DCM hold                      |
| recovery_error | m     | 0.03    | (0, 1]         | a push is recovered when the DCM error stays below this for 0.5 s |
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, List, Optional, Sequence, Tuple

import numpy as np

from .. import _core
from ..simulation import resolve
from .plants import Targets

CONTROLLERS = ("nmpc", "baseline", "ankle")
ROBOTS = ("lipfm", "g1", "talos", "gazelle-like")
HUMANOIDS = ("g1", "talos")
RECOVERY_HOLD = 0.5  # [s]
STATS_WINDOW = 1.0   # [s] strategy shares, max solve time


@dataclass
class Push:
    """A push at walk time ``start`` [s]: ``force`` (fx, fy) [N, world] for ``duration`` [s]."""

    start: float
    force: Tuple[float, float]
    duration: float = 0.1
    source: str = "script"

    def acting(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass
class Event:
    time: float
    kind: str      # push, push_end, recovered, fall, reset, switch, stop, start, velocity
    text: str


class LiveSession:
    def __init__(self, robot: str = "lipfm", controller: str = "nmpc",
                 velocity: Sequence[float] = (0.2, 0.0, 0.0), step_capacity: int = 2000,
                 stand_gain: float = 3.0, recovery_error: float = 0.03, rerun=None) -> None:
        if robot not in ROBOTS:
            raise ValueError(f"robot: must be one of {', '.join(ROBOTS)}, got {robot!r}")
        if controller not in CONTROLLERS:
            raise ValueError(f"controller: must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
        if not (isinstance(step_capacity, int) and 10 <= step_capacity <= 100000):
            raise ValueError(f"step_capacity: must be an integer in [10, 100000], got {step_capacity!r}")
        if not 0.0 < stand_gain <= 20.0:
            raise ValueError(f"stand_gain: must be in (0, 20] 1/s, got {stand_gain!r}")
        if not 0.0 < recovery_error <= 1.0:
            raise ValueError(f"recovery_error: must be in (0, 1] m, got {recovery_error!r}")
        self.robot = robot
        self.params = None
        base = {}
        if robot in HUMANOIDS:
            from ..fullbody.robot_parameters import robot_parameters

            self.params = robot_parameters(robot)
            base = dict(self.params.overrides())
        self.base_overrides = base
        self.scenario = resolve(None, base)
        self.core = self.scenario.core_parameters()
        self.controllers = []
        for name in CONTROLLERS:
            sc = resolve(None, {**base, "controller.type": name})
            self.controllers.append(sc.build_controller(sc.core_parameters()))
        self.switch = _core.SwitchingController(self.controllers, CONTROLLERS.index(controller))
        self.pending_controller: Optional[str] = None
        self.robot_params = self.core.robot
        self.gait = self.core.gait
        self.settings = self.core.settings
        self.T = self.gait.step_duration
        self.omega = self.robot_params.omega()
        self.lookahead = (self.settings.preview_time + self.switch.horizon_length() * self.settings.horizon_stage_time
                          + self.T)
        self.step_capacity = step_capacity
        self.stand_gain = stand_gain
        self.recovery_error = recovery_error
        self.generator = _core.VelocityFootstepGenerator(self.T, self.gait.step_width)
        self.command = _core.VelocityCommand()
        self.set_velocity(velocity, log=False)
        if robot in HUMANOIDS:
            from .plants import HumanoidPlant

            self.plant = HumanoidPlant(robot, self.core, self.params)
        elif robot == "gazelle-like":
            from .plants import GazellePlant

            self.plant = GazellePlant(self.core)
        else:
            from .plants import LipfmPlant

            self.plant = LipfmPlant(self.core)
        self.names = list(_core.Walker.target_names)
        self.ix = {n: i for i, n in enumerate(self.names)}
        self.row = np.zeros(len(self.names))
        self.rerun = rerun
        self.events: List[Event] = []
        self.pushes: List[Push] = []
        self.recoveries: List[dict] = []  # per recovered push: start, force, peak DCM error, recovery time
        self._stats: Deque[np.ndarray] = deque()
        self.reset(log=False)

    # -- commands (keys, script) ------------------------------------------------------------------
    def set_velocity(self, velocity: Sequence[float], log: bool = True) -> None:
        c = _core.VelocityCommand()
        c.vx, c.vy, c.yaw_rate = (float(v) for v in velocity)
        why = _core.validate_velocity(c, self.T)
        if why:
            raise ValueError(why)
        self.command = c
        if log:
            self._event("velocity", f"velocity command {c.vx:+.2f} m/s, {c.vy:+.2f} m/s, {c.yaw_rate:+.2f} rad/s")

    @property
    def velocity(self) -> Tuple[float, float, float]:
        return (self.command.vx, self.command.vy, self.command.yaw_rate)

    def push(self, force: Sequence[float], duration: float = 0.1, start: Optional[float] = None,
             source: str = "key") -> Push:
        p = Push(self.time if start is None else float(start), (float(force[0]), float(force[1])), float(duration),
                 source)
        self.pushes.append(p)
        return p

    def request_controller(self, name: str) -> None:
        if name not in CONTROLLERS:
            raise ValueError(f"controller: must be one of {', '.join(CONTROLLERS)}, got {name!r}")
        if name == self.controller_name and self.pending_controller is None:
            return
        self.pending_controller = name
        if self.walker is None:  # standing: no touchdown to wait for
            self._apply_switch()

    def next_controller(self) -> str:
        cur = self.pending_controller or self.controller_name
        name = CONTROLLERS[(CONTROLLERS.index(cur) + 1) % len(CONTROLLERS)]
        self.request_controller(name)
        return name

    @property
    def controller_name(self) -> str:
        return CONTROLLERS[self.switch.active]

    def toggle_walking(self) -> None:
        if self.walking:
            self.stop()
        else:
            self.start()

    def stop(self) -> None:
        if not self.walking or self.walker is None:
            return
        self.walking = False
        w = self.walker
        first = w.phase  # phase p runs step p - 1: step p is the next one not begun
        if first <= len(self.steps) - 1:
            support_name = self._support_of_step(first)
            fh = self._landing_positions()
            support = fh[support_name]
            yaw = 0.0  # the support foot's heading: that of its last step before `first` (else the start's)
            for k in range(first - 1, -1, -1):
                if (self.steps[k].foot == _core.Foot.left) == (support_name == "left"):
                    yaw = float(self.steps[k].yaw)
                    break
            swing = _core.Foot.right if support_name == "left" else _core.Foot.left
            s = self.generator.stop(swing, support, yaw)
            try:
                w.replace_steps(first, [s])
                self.steps[first:] = [s]
                # the feet after the stop step (where a start before the walk ends goes on from)
                swing_name = "right" if support_name == "left" else "left"
                self._pos[support_name], self._yaw[support_name] = np.array(support, dtype=float), yaw
                self._pos[swing_name], self._yaw[swing_name] = np.array(s.position, dtype=float), float(s.yaw)
            except ValueError:
                pass
        self._event("stop", "stop: the next step lands beside the support foot, then stand")

    def start(self) -> None:
        if self.walking:
            return
        self.walking = True
        if self.walker is None:
            left, right = self.plant.feet()
            self._new_walker(np.asarray(left), np.asarray(right), self._feet_yaw)
        self._event("start", "walk")

    def reset(self, log: bool = True) -> None:
        """Back to the start: the plant stands at the origin, a new walk begins (after a fall, too)."""
        origin = np.array(self.core.gait.origin, dtype=float)
        self.plant.reset(origin)
        half = 0.5 * self.robot_params.pelvis_width
        self.time = 0.0 if not log else self.time
        self.fallen: Optional[str] = None
        self.walking = True
        self.pushes = [p for p in self.pushes if p.start > self.time]  # scripted pushes still to come
        self._watch: List[dict] = []  # pushes begun, not recovered yet: push, peak DCM error, below_since
        self._new_walker(origin + (0, half), origin - (0, half))
        if log:
            self._event("reset", "reset: standing at the start again")

    # -- the walk -------------------------------------------------------------------------------
    def _new_walker(self, left: np.ndarray, right: np.ndarray, yaws: Tuple[float, float] = (0.0, 0.0)) -> None:
        plan = _core.FootstepPlanData()
        plan.left_foot, plan.right_foot = np.asarray(left, float), np.asarray(right, float)
        plan.left_yaw, plan.right_yaw = float(yaws[0]), float(yaws[1])
        plan.origin = 0.5 * (plan.left_foot + plan.right_foot)
        plan.initial_double_support = plan.final_double_support = self.T
        self._yaw = {"left": float(yaws[0]), "right": float(yaws[1])}
        self._feet_yaw = (float(yaws[0]), float(yaws[1]))
        self._pos = {"left": plan.left_foot.copy(), "right": plan.right_foot.copy()}
        self._initial_pos = {"left": plan.left_foot.copy(), "right": plan.right_foot.copy()}
        swing = "left" if self.gait.first_swing_left else "right"
        n = int(math.ceil(self.lookahead / self.T)) + 1
        steps = []
        for _ in range(n):
            steps.append(self._next_step(swing))
            swing = "right" if swing == "left" else "left"
        plan.steps = steps
        self.steps = list(steps)
        self.walker = _core.Walker(self.robot_params, plan, self.settings, self.switch, self.step_capacity)
        self.walk_start = self.time
        self._prev_support = 0

    def _next_step(self, swing: str):
        support = "right" if swing == "left" else "left"
        foot = _core.Foot.left if swing == "left" else _core.Foot.right
        s = self.generator.next(foot, self._pos[support], self._yaw[support], self.command)
        self._pos[swing], self._yaw[swing] = np.array(s.position, dtype=float), float(s.yaw)
        return s

    def _support_of_step(self, k: int) -> str:
        """The foot that stands while step k swings (steps alternate)."""
        first_swing = "left" if self.steps[0].foot == _core.Foot.left else "right"
        swing = first_swing if k % 2 == 0 else ("right" if first_swing == "left" else "left")
        return "right" if swing == "left" else "left"

    def _landing_positions(self):
        """Where each foot stands after the steps that have landed or are swinging now (adapted footholds)."""
        fh = self.walker.footholds()  # phase j's reference ZMP; step k lands at phase k + 2's
        pos = dict(self._initial_pos)
        for k in range(min(self.walker.phase, len(self.steps))):
            name = "left" if self.steps[k].foot == _core.Foot.left else "right"
            pos[name] = np.array(fh[k + 2], dtype=float) if k + 2 < len(fh) else pos[name]
        return pos

    def _extend_plan(self) -> None:
        w = self.walker
        if not self.walking or w is None:
            return
        n = len(self.steps)
        phase = w.phase
        ahead = (w.step_duration - w.time_in_phase) + max(0, n - max(phase, 0)) * self.T
        while ahead < self.lookahead and n < self.step_capacity - 1:
            # from the last planned step (a step lookahead ahead is never the one adapted now)
            swing = "right" if self.steps[-1].foot == _core.Foot.left else "left"
            s = self._next_step(swing)
            try:
                w.append_steps([s])
            except ValueError:
                break
            self.steps.append(s)
            n += 1
            ahead += self.T

    def _apply_switch(self) -> None:
        if self.pending_controller is None:
            return
        old = self.controller_name
        self.switch.select(CONTROLLERS.index(self.pending_controller))
        self._event("switch", f"controller {old} -> {self.controller_name}")
        self.pending_controller = None

    # -- one tick ---------------------------------------------------------------------------------
    def push_force(self, t: float) -> np.ndarray:
        f = np.zeros(2)
        for p in self.pushes:
            if p.acting(t):
                f += p.force
        return f

    def tick(self) -> bool:
        """One control tick; False once fallen (reset() walks again)."""
        if self.fallen:
            return False
        t = self.time
        for p in self.pushes:  # push start / end events
            if abs(t - p.start) < 0.5 * self.settings.tick:
                self._watch.append({"push": p, "peak": 0.0, "below_since": None})
                self._event("push", f"push {math.hypot(*p.force):.0f} N toward {_direction(p.force)} "
                            f"({p.force[0]:+.0f}, {p.force[1]:+.0f}) N for {p.duration:.2f} s ({p.source})")
            if abs(t - (p.start + p.duration)) < 0.5 * self.settings.tick:
                self._event("push_end", "push ended")
        push = self.push_force(t)
        dcm, theta, rate = self.plant.measure()
        r, ix = self.row, self.ix
        tg = Targets()
        if self.walker is not None:
            self._extend_plan()
            self.walker.hold_standing(bool(np.any(push != 0)))
            report = getattr(self.plant, "report_landing", None)
            if report is not None:  # the humanoid's measured landing / touchdown (r: the last tick's row)
                report(self.walker, self._prev_support, r[[ix["swing_target_x"], ix["swing_target_y"]]])
            if self.walker.tick(dcm, theta, rate, r):
                tg.support = int(r[ix["support"]])
                tg.cmp = r[[ix["cmp_x"], ix["cmp_y"]]]
                tg.zmp = r[[ix["zmp_x"], ix["zmp_y"]]]
                tg.hip = r[[ix["hip_accel_roll"], ix["hip_accel_pitch"]]]
                tg.left = r[[ix["left_foot_x"], ix["left_foot_y"], ix["left_foot_z"]]]
                tg.right = r[[ix["right_foot_x"], ix["right_foot_y"], ix["right_foot_z"]]]
                tg.time_in_phase, tg.step_duration = r[ix["time_in_phase"]], r[ix["step_duration"]]
                tg.swing_target = r[[ix["swing_target_x"], ix["swing_target_y"]]]
                tg.left_yaw, tg.right_yaw = r[ix["left_foot_yaw"]], r[ix["right_foot_yaw"]]
                tg.frame_yaw = r[ix["frame_yaw"]]
                self._feet_yaw = (float(tg.left_yaw), float(tg.right_yaw))
                err = float(math.hypot(r[ix["dcm_error_x"]], r[ix["dcm_error_y"]]))
                if tg.support != self._prev_support and self._prev_support != 0 or \
                        (self._prev_support == 0 and tg.support != 0 and self.pending_controller):
                    self._apply_switch()  # touchdown (or lift-off after a double support)
                self._prev_support = tg.support
                self._stats.append(np.array((t, abs(r[ix["zmp_offset_x"]]) + abs(r[ix["zmp_offset_y"]]),
                                             abs(r[ix["hip_accel_roll"]]) + abs(r[ix["hip_accel_pitch"]]),
                                             math.hypot(r[ix["step_position_change_x"]], r[ix["step_position_change_y"]]),
                                             abs(r[ix["step_time_change"]]), r[ix["solve_time_us"]])))
            else:
                self.walker = None  # the walk ended (a stop): stand
                self.walking = False
                self._event("stand", "standing")
        if self.walker is None:
            left, right = self.plant.feet()
            centre = 0.5 * (np.asarray(left) + np.asarray(right))
            p = centre + (1.0 + self.stand_gain / self.omega) * (dcm - centre)
            lo = np.minimum(left, right) - 0.5 * np.array((self.robot_params.foot_length, self.robot_params.foot_width))
            hi = np.maximum(left, right) + 0.5 * np.array((self.robot_params.foot_length, self.robot_params.foot_width))
            tg.support, tg.cmp, tg.zmp = 0, np.clip(p, lo, hi), np.clip(p, lo, hi)
            tg.left, tg.right = np.r_[left, 0.0], np.r_[right, 0.0]
            tg.left_yaw, tg.right_yaw = self._feet_yaw  # the feet keep the headings they landed with
            tg.frame_yaw = math.atan2(math.sin(tg.left_yaw) + math.sin(tg.right_yaw),
                                      math.cos(tg.left_yaw) + math.cos(tg.right_yaw))
            err = float(np.hypot(*(dcm - centre)))
            r[:] = np.nan
            r[ix["t"]] = t
        self.dcm_error = err
        self.plant.control(tg, push, err)
        self.targets = tg
        self.plant.step()
        self.time = t + self.settings.tick
        while self._stats and self._stats[0][0] < self.time - STATS_WINDOW:
            self._stats.popleft()
        self._check_recovery(err)
        reason = self.plant.fall_reason()
        if reason is not None:
            self.fallen = reason
            self._event("fall", f"fell: {reason} (reset: the reset key)")
            return False
        if self.rerun is not None:
            self.rerun.tick(self)
        return True

    def _check_recovery(self, err: float) -> None:
        """Per push begun and not yet recovered: its peak DCM error, and its recovery once it has ended."""
        done = []
        for item in self._watch:
            p = item["push"]
            item["peak"] = max(item["peak"], err)
            if self.time < p.start + p.duration:
                continue
            if err >= self.recovery_error:
                item["below_since"] = None
            elif item["below_since"] is None:
                item["below_since"] = self.time
            elif self.time - item["below_since"] >= RECOVERY_HOLD:
                after = item["below_since"] - (p.start + p.duration)
                self._event("recovered", f"recovered: DCM error below {self.recovery_error * 1000:.0f} mm for "
                            f"{RECOVERY_HOLD:.1f} s from {after:.2f} s after the push ended (peak DCM error "
                            f"{1000 * item['peak']:.0f} mm)")
                self.recoveries.append({"push_start_s": p.start, "force_N": list(p.force),
                                        "peak_dcm_error_m": item["peak"], "recovered_after_s": after})
                done.append(item)
        for item in done:
            self._watch.remove(item)

    # -- what the overlay shows -------------------------------------------------------------------
    def shares(self) -> Tuple[float, float, float, float]:
        """Strategy activity over the last second: each command relative to its bound (ankle: |p_c| / half the
        foot, hip: |theta''| / torso accel max, step position: |delta u| / 0.2 m, step timing: |delta T| / 0.2 s),
        normalised to sum 1 (zeros when none acts)."""
        if not self._stats:
            return (0.0, 0.0, 0.0, 0.0)
        a = np.array(self._stats)
        rp = self.robot_params
        acc = np.asarray(rp.torso.accel_max, dtype=float)
        norm = np.array((0.5 * (rp.foot_length + rp.foot_width), float(np.sum(np.abs(acc))) or 1.0, 0.2, 0.2))
        act = np.nanmean(a[:, 1:5], axis=0) / norm
        s = float(np.sum(act))
        return tuple(float(x) for x in (act / s if s > 1e-9 else np.zeros(4)))

    def max_solve_time_us(self) -> float:
        if not self._stats:
            return 0.0
        return float(np.nanmax(np.array(self._stats)[:, 5]))

    def overlay(self) -> Tuple[str, str]:
        """The overlay's two columns (labels, values)."""
        r, ix = self.row, self.ix
        sa, sh, sp, st = self.shares()
        walking = "walking" if self.walking else ("standing" if self.walker is None else "stopping")
        ctrl = self.controller_name + (f" -> {self.pending_controller} at touchdown" if self.pending_controller else "")
        lines = [("robot / controller", f"{self.robot} / {ctrl}"),
                 ("time", f"{self.time:7.2f} s  {walking}"),
                 ("velocity command", "%+.2f %+.2f m/s %+.2f rad/s" % self.velocity),
                 ("DCM error", f"{self.dcm_error * 1000:6.1f} mm"),
                 ("strategy (1 s)", f"ankle {sa:4.0%} hip {sh:4.0%} step {sp:4.0%} timing {st:4.0%}")]
        if self.walker is not None and not np.isnan(r[ix["next_foothold_x"]]):
            lines += [("next foothold", "%+.3f %+.3f m (du %+.3f %+.3f)" % (
                r[ix["next_foothold_x"]], r[ix["next_foothold_y"]], r[ix["step_position_change_x"]],
                r[ix["step_position_change_y"]])),
                ("step timing", f"{r[ix['time_in_phase']]:.2f} / {r[ix['step_duration']]:.2f} s "
                 f"(dT {r[ix['step_time_change']]:+.3f} s, nominal {self.T:.2f} s)")]
        lines.append(("solve time (max 1 s)", f"{self.max_solve_time_us():.0f} us"))
        push = self.push_force(self.time)
        if np.any(push != 0):
            lines.append(("PUSH", f"{push[0]:+.0f} {push[1]:+.0f} N"))
        if self.fallen:
            lines.append(("FALLEN", self.fallen))
        return "\n".join(k for k, _ in lines), "\n".join(v for _, v in lines)

    def _event(self, kind: str, text: str) -> None:
        e = Event(self.time, kind, text)
        self.events.append(e)
        if self.on_event is not None:
            self.on_event(e)

    on_event = None  # called with every Event (the CLI prints them)


def _direction(f) -> str:
    if abs(f[0]) >= 2 * abs(f[1]):
        return "+x" if f[0] > 0 else "-x"
    if abs(f[1]) >= 2 * abs(f[0]):
        return "+y" if f[1] > 0 else "-y"
    return ("+x" if f[0] > 0 else "-x") + ("+y" if f[1] > 0 else "-y")
