"""Full-body physics: the walker (pattern + NMPC/baseline/ankle controller of the C++ core) on a
MuJoCo biped of our own (``models/gazelle_like.xml``) through a whole-body layer (COM tracking
with DCM feedback, swing feet, torso flywheel, analytic leg IK, ZMP through ankle damping control).

Optional extra: ``pip install .[fullbody]`` (mujoco, imageio, imageio-ffmpeg). This package
imports without mujoco (the CLI lists it); ``simulate_fullbody`` raises ImportError with that hint.
"""
from __future__ import annotations

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):  # headless: offscreen rendering via EGL
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

MISSING_HINT = "dcmpc fullbody needs MuJoCo: pip install 'dcmpc[fullbody]' (mujoco, imageio, imageio-ffmpeg)"


def available() -> bool:
    """True when mujoco can be imported."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def __getattr__(name):
    if name in ("simulate_fullbody", "FullBodySettings"):
        if not available():
            raise ImportError(MISSING_HINT)
        from . import simulate

        return getattr(simulate, name)
    raise AttributeError(name)


__all__ = ["FullBodySettings", "simulate_fullbody", "available"]
