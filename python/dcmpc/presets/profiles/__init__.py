"""Packaged push force profiles (CSV, format: :mod:`dcmpc.profile`), usable as ``push.profile``.

``fig8-push.csv``: the Fig. 8 experiment push, "measured-style" but synthetic (the paper's sensor
data are not published): forward (+x), peak 348.1 N, duration 0.174 s, impulse 16.8 N s (paper
Sec. V and Fig. 7). Shape: a gamma pulse F(t) = F_peak (t/t_p)^2 exp(2 (1 - t/t_p)) with
t_p = 0.0261 s (fast rise, long decaying tail, as a rod impact), times a half-cosine taper over
the last 0.02 s so that it is exactly 0 N at 0.174 s; t_p is chosen so that the trapezoidal
impulse is 16.8 N s. Sampled every 1 ms, no noise. The file's comment header says the same.
"""
from __future__ import annotations

import os

PROFILE_DIR = os.path.dirname(os.path.abspath(__file__))


def path(name: str) -> str:
    """Absolute path of the packaged profile ``name`` (file name without ``.csv``)."""
    return os.path.join(PROFILE_DIR, f"{name}.csv")


def fig8_profile_path() -> str:
    """Absolute path of ``fig8-push.csv`` (e.g. ``simulate(overrides={"push.profile": fig8_profile_path()})``)."""
    return path("fig8-push")
