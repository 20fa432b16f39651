"""``dcmpc live --headless``: the live loop in lockstep simulated time (no wall-clock pacing, so the
machine's load cannot change the outcome), scripted pushes in place of the mouse, and an offscreen frame
at the end (``--screenshot``). The summary says what happened (events: push, recovery, fall, switches)
and how long the ticks took (the real-time margin of the loop without drawing).
"""
from __future__ import annotations

import time
from typing import Any, Dict, Optional

import numpy as np

from .script import Script
from .session import LiveSession


def apply_script(session: LiveSession, script: Optional[Script]) -> None:
    if script is None:
        return
    if script.velocity is not None:
        session.set_velocity(script.velocity, log=False)
    for p in script.pushes:
        session.pushes.append(p)


class ScriptClock:
    """Controller switches and velocity changes of a script, fired when their time comes."""

    def __init__(self, script: Optional[Script]) -> None:
        self.items = []
        if script is not None:
            self.items += [(t, "switch", name) for t, name in script.switches]
            self.items += [(t, "velocity", v) for t, v in script.velocity_changes]
        self.items.sort(key=lambda x: x[0])

    def __call__(self, session: LiveSession) -> None:
        while self.items and self.items[0][0] <= session.time + 1e-9:
            _, kind, value = self.items.pop(0)
            if kind == "switch":
                session.request_controller(value)
            else:
                session.set_velocity(value)


def run_headless(session: LiveSession, duration: float, script: Optional[Script] = None,
                 screenshot: Optional[str] = None, references: bool = False, width: int = 960,
                 height: int = 540) -> Dict[str, Any]:
    """Run ``duration`` [s] of walk time; returns the summary (events, fell, recovered, tick times)."""
    apply_script(session, script)
    clock = ScriptClock(script)
    ticks = []
    start = time.perf_counter()
    while session.time < duration - 1e-9:
        clock(session)
        t0 = time.perf_counter()
        ok = session.tick()
        ticks.append(time.perf_counter() - t0)
        if not ok:
            break
    wall = time.perf_counter() - start
    tick_s = np.array(ticks) if ticks else np.zeros(1)
    pushes = [e for e in session.events if e.kind == "push"]
    recovered = [e for e in session.events if e.kind == "recovered"]
    summary: Dict[str, Any] = {
        "robot": session.robot, "controller": session.controller_name, "sim_time_s": round(session.time, 6),
        "fell": session.fallen is not None, "fall_reason": session.fallen,
        "pushes": len(pushes), "recovered_pushes": len(recovered),
        "recovered": bool(pushes) and len(recovered) == len(pushes) and session.fallen is None,
        "recoveries": session.recoveries,
        "events": [{"time_s": round(e.time, 4), "kind": e.kind, "text": e.text} for e in session.events],
        "wall_time_s": wall,
        "real_time_factor": session.time / wall if wall > 0 else None,
        "tick_time_ms": {"mean": 1e3 * float(tick_s.mean()), "p50": 1e3 * float(np.percentile(tick_s, 50)),
                         "p99": 1e3 * float(np.percentile(tick_s, 99)), "max": 1e3 * float(tick_s.max())},
        "control_period_ms": 1e3 * session.settings.tick,
    }
    if screenshot is not None:
        from .draw import OffscreenFrame, save_png

        frame = OffscreenFrame(session.plant.model, width, height)
        try:
            save_png(screenshot, frame.render(session))
            paths = {"screenshot": screenshot}
            if references:  # for tests: the same frame without the robot, and without the overlay
                stem = screenshot[:-4] if screenshot.lower().endswith(".png") else screenshot
                paths["no_robot"] = save_png(stem + ".no-robot.png", frame.render(session, hide_robot=True))
                paths["no_overlay"] = save_png(stem + ".no-overlay.png", frame.render(session, overlay=False))
            summary["images"] = paths
        finally:
            frame.close()
    return summary
