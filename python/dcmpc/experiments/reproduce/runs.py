"""The single walks of ``dcmpc reproduce`` (Figs. 3, 5, 6 and 8): scenario overrides per figure."""
from __future__ import annotations

from typing import Any, Dict, List, Tuple

from .paper import PUSH_DURATION_S
from .plan import IN_PLACE_GAIT, POINT_FOOT_GAIT, PUSH_STEP


def _push(fx: float, fy: float, step: int = PUSH_STEP, time_s: float = 0.0,
          duration: float = PUSH_DURATION_S) -> Dict[str, Any]:
    return {"push.force": [fx, fy], "push.duration": duration, "push.step": step, "push.time": time_s}


def fig3_runs() -> Dict[str, Dict[str, Any]]:
    """Fig. 3: 470 N forward and 320 N side (+y) at the start of the 2nd step, flat-foot NMPC."""
    nmpc = {"controller.type": "nmpc"}
    return {"fig3a": {**nmpc, **_push(470.0, 0.0)}, "fig3b": {**nmpc, **_push(0.0, 320.0)}}


FIG5_PRESETS: Tuple[str, ...] = ("fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing")


def fig5_runs() -> Dict[str, Dict[str, Any]]:
    """Fig. 5: the four strategy presets, 200 N forward at the start of the 2nd step (the presets
    carry the Fig. 5 set-up: walking in place, x foot speed limit 2 m/s, Sec. IV-A)."""
    return {preset: {"controller.type": "nmpc", "controller.preset": preset, **_push(200.0, 0.0)}
            for preset in FIG5_PRESETS}


def fig6_run() -> Dict[str, Any]:
    """Fig. 6: point foot, stride 0.1 m, 0.6 s phases, 290 N at 0.4 s of the 2nd step."""
    return {"controller.type": "nmpc", "controller.preset": "point-foot", **POINT_FOOT_GAIT,
            **_push(290.0, 0.0, time_s=0.4)}


#: Fig. 8's push: the experiment preset walking in place, pushed forward during the 4th step
FIG8_PUSH_STEP, FIG8_PUSH_TIME = 4, 0.1


def fig8_run(profile_path: str) -> Dict[str, Any]:
    """Fig. 8: the experiment preset (H = 10, 2 ms loop, hip off) walking in place under the
    packaged measured-style force profile."""
    return {"controller.type": "nmpc", "controller.preset": "experiment", **IN_PLACE_GAIT,
            "push.profile": profile_path, "push.step": FIG8_PUSH_STEP, "push.time": FIG8_PUSH_TIME}


def paper_force_checks() -> List[Tuple[str, Dict[str, Any]]]:
    """Is the paper's own push recovered? (both NMPC variants, Figs. 3 and 6, and δT off at 410 N)"""
    out = []
    for variant in ("consistent", "reference"):
        base = {"controller.type": "nmpc", "controller.variant": variant}
        out.append((f"forward 470 N ({variant})", {**base, **_push(470.0, 0.0)}))
        out.append((f"side +y 320 N ({variant})", {**base, **_push(0.0, 320.0)}))
        out.append((f"side -y 320 N ({variant})", {**base, **_push(0.0, -320.0)}))
        out.append((f"forward 410 N, no step timing ({variant})",
                    {**base, "controller.disable": ["step-timing"], **_push(410.0, 0.0)}))
    out.append(("point foot 290 N at 0.4 s", fig6_run()))
    return out
