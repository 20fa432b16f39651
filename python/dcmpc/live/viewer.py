"""``dcmpc live``: the session in MuJoCo's interactive viewer (``mujoco.viewer.launch_passive``), paced to the
wall clock. MuJoCo's own mouse perturbation (double-click a body, then Ctrl + right drag) pushes the robot
(the LIPFM: its COM sphere); the keys of :data:`KEYS` (none of them bound by MuJoCo's viewer) drive the walk.

Pacing: per frame (at most 60 Hz) the loop runs the control ticks that bring simulated time to the wall clock
(for at most TICK_BUDGET of wall time, so that the window stays responsive). When they cannot keep up
(the humanoids' whole-body QP in Python is slower than 1 ms per tick on a small machine), the overlay says ``NOT REAL TIME`` with the measured factor (simulated / wall time over the last
second) and the walk goes on slower instead of skipping ticks: the dynamics are never stepped coarser.
"""
from __future__ import annotations

import math
import queue
import time
from typing import Dict, Optional, Tuple

import numpy as np

from .headless import ScriptClock, apply_script
from .script import Script
from .session import LiveSession

FRAME = 1.0 / 60.0  # [s] the frame period aimed at
TICK_BUDGET = 0.1  # [s] most wall time of control ticks between two frames (the window stays responsive)
VELOCITY_STEP = (0.05, 0.05, 0.1)  # vx [m/s], vy [m/s], yaw rate [rad/s] per key press
PUSH_FORCE_STEP = 10.0  # [N]

# GLFW key codes -> (action, help)
KEYS: Dict[int, Tuple[str, str]] = {
    328: ("vx+", "numpad 8: forward velocity +0.05 m/s"),
    322: ("vx-", "numpad 2: forward velocity -0.05 m/s"),
    324: ("vy+", "numpad 4: lateral velocity +0.05 m/s (left)"),
    326: ("vy-", "numpad 6: lateral velocity -0.05 m/s (right)"),
    327: ("wz+", "numpad 7: yaw rate +0.1 rad/s (turn left)"),
    329: ("wz-", "numpad 9: yaw rate -0.1 rad/s (turn right)"),
    325: ("v0", "numpad 5: velocity command zero (step in place)"),
    297: ("push", "F8 (or 6): scripted push of the chosen force and direction (0.1 s)"),
    54: ("push", ""),
    334: ("force+", "numpad +: push force +10 N"),
    333: ("force-", "numpad -: push force -10 N"),
    332: ("dir+", "numpad *: push direction +45 deg"),
    331: ("dir-", "numpad /: push direction -45 deg"),
    298: ("controller", "F9 (or 7): next controller (nmpc, baseline, ankle) at the next touchdown"),
    55: ("controller", ""),
    299: ("walk", "F10 (or 8): stop / start walking"),
    56: ("walk", ""),
    301: ("reset", "F12 (or 9): reset (after a fall)"),
    57: ("reset", ""),
}


def keys_help() -> str:
    lines = [h for _, h in KEYS.values() if h]
    return "keys (none of them bound by MuJoCo's viewer):\n  " + "\n  ".join(lines) + \
        "\nmouse: MuJoCo's perturbation (double-click a body, Ctrl + right drag: a force on it)"


class KeyState:
    def __init__(self, force: float = 60.0, direction_deg: float = 90.0) -> None:
        self.force = force
        self.direction = direction_deg

    def push_vector(self) -> Tuple[float, float]:
        a = math.radians(self.direction)
        return (self.force * math.cos(a), self.force * math.sin(a))


def handle_key(session: LiveSession, ks: KeyState, action: str) -> None:
    vx, vy, wz = session.velocity
    try:
        if action in ("vx+", "vx-", "vy+", "vy-", "wz+", "wz-", "v0"):
            if action == "v0":
                vx = vy = wz = 0.0
            else:
                i = "xyz".index(action[1]) if action[0] == "v" else 2
                sign = 1.0 if action.endswith("+") else -1.0
                v = [vx, vy, wz]
                v[i] = round(v[i] + sign * VELOCITY_STEP[i], 3)
                vx, vy, wz = v
            session.set_velocity((vx, vy, wz))
        elif action == "push":
            session.push(ks.push_vector(), 0.1, source="key")
        elif action in ("force+", "force-"):
            ks.force = max(0.0, min(2000.0, ks.force + (PUSH_FORCE_STEP if action == "force+" else -PUSH_FORCE_STEP)))
        elif action in ("dir+", "dir-"):
            ks.direction = (ks.direction + (45.0 if action == "dir+" else -45.0)) % 360.0
        elif action == "controller":
            session.next_controller()
        elif action == "walk":
            session.toggle_walking()
        elif action == "reset":
            session.reset()
    except ValueError as exc:  # a velocity outside the generator's range: say so, keep the old one
        session._event("rejected", str(exc))


def run_viewer(session: LiveSession, script: Optional[Script] = None, duration: Optional[float] = None,
               push_force: float = 60.0, push_direction: float = 90.0, pretty: bool = False) -> Dict[str, float]:
    """Run until the window closes (or ``duration`` [s] of walk time); returns the measured pacing."""
    import mujoco
    import mujoco.viewer

    apply_script(session, script)
    clock = ScriptClock(script)
    ks = KeyState(push_force, push_direction)
    pressed: "queue.Queue[int]" = queue.Queue()
    plant = session.plant
    m, d = plant.model, plant.data
    if not pretty:  # no shadows, no reflections: software rendering (no GPU) stays fast enough to keep up
        m.light_castshadow[:] = 0
        m.mat_reflectance[:] = 0.0
    window: list = []  # (wall, sim) of the last second
    worst = math.inf
    lagging_frames = frames = 0
    tick_wall = sync_wall = sim_total = 0.0
    with mujoco.viewer.launch_passive(m, d, key_callback=pressed.put) as v:
        wall0, sim0 = time.perf_counter(), session.time
        run_start = wall0  # (the window's start-up not counted)
        while v.is_running() and (duration is None or session.time < duration):
            frame_start = time.perf_counter()
            while not pressed.empty():
                key = pressed.get()
                if key in KEYS:
                    handle_key(session, ks, KEYS[key][0])
                    if KEYS[key][0] == "reset":
                        wall0, sim0 = time.perf_counter(), session.time
            target = sim0 + (time.perf_counter() - wall0)
            sim_before = session.time
            while session.time < target and time.perf_counter() - frame_start < TICK_BUDGET:
                clock(session)
                if not session.tick():
                    break
            now = time.perf_counter()
            tick_wall += now - frame_start
            sim_total += session.time - sim_before
            if session.time < target - 0.05 or session.fallen:  # behind: go on from here (slower, said on screen)
                if not session.fallen:
                    lagging_frames += 1
                wall0, sim0 = now, session.time
            window.append((now, session.time))
            while window and window[0][0] < now - 1.0:
                window.pop(0)
            factor = ((window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])
                      if len(window) > 1 and window[-1][0] > window[0][0] else 1.0)
            if len(window) > 1 and window[-1][0] - window[0][0] > 0.9:  # a full second measured
                worst = min(worst, factor)
            frames += 1
            left, right = session.overlay()
            left += f"\npush key (F8)\nreal time"
            right += "\n%.0f N toward %.0f deg" % (ks.force, ks.direction)
            right += ("\n%.2fx" % factor) if factor > 0.97 else ("\nNOT REAL TIME: %.2fx" % factor)
            with v.lock():
                plant.sync_model()
                v.user_scn.ngeom = 0
                from .draw import add_markers

                add_markers(v.user_scn, session)
                d.xfrc_applied[:] = 0.0
            v.set_texts([(mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right)]
                        + ([(mujoco.mjtFontScale.mjFONTSCALE_200, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                             "FALLEN", f"{session.fallen}: F12 (or 9) resets")] if session.fallen else []))  # locks itself
            t_sync = time.perf_counter()
            v.sync()
            with v.lock():
                plant.external[:] = d.xfrc_applied  # the viewer's mouse perturbation (zero without one)
            sync_wall += time.perf_counter() - t_sync
            rest = FRAME - (time.perf_counter() - frame_start)
            if rest > 0:
                time.sleep(rest)
    wall = time.perf_counter() - run_start
    return {"frames": frames, "lagging_frames": lagging_frames, "worst_factor": worst if worst < math.inf else 1.0,
            "wall_s": wall, "sim_s": sim_total, "real_time_factor": sim_total / wall if wall > 0 else 0.0,
            "tick_ms_per_sim_ms": tick_wall / sim_total if sim_total > 0 else 0.0,
            "sync_ms_per_frame": 1e3 * sync_wall / frames if frames else 0.0}
