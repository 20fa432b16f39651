"""Shared colours and helpers for dcmpc figures (the released code's colour scheme)."""
from __future__ import annotations

from typing import Iterator, Tuple

import numpy as np

LEFT_FOOT = (0.929, 0.694, 0.125)   # yellow, as in the paper's Fig. 3 and the released code
RIGHT_FOOT = (0.55, 0.55, 0.55)     # grey
SUPPORT_ALPHA = 0.25
COM = "#2a9d3c"                     # green
DCM = "#1f5fbf"                     # blue
PUSH = "#d62728"                    # red
LIMIT = "#555555"
SIGNAL = "#1a1a1a"
MUTED = "#8a8a8a"

RAD_TO_DEG = 180.0 / np.pi


def runs(values: np.ndarray) -> Iterator[Tuple[int, int, float]]:
    """Contiguous runs of equal values: (first index, last index + 1, value)."""
    if len(values) == 0:
        return
    edges = np.flatnonzero(np.diff(values) != 0) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [len(values)]))
    for a, b in zip(starts, stops):
        yield int(a), int(b), float(values[a])


def foot_color(support_value: float):
    """Colour of the support foot for a ``support`` channel value (1 left, 2 right), else None."""
    return {1.0: LEFT_FOOT, 2.0: RIGHT_FOOT}.get(float(support_value))


# -- multi-run figures (Fig. 4 map, Fig. 5 overlay, attribution) ------------------------------------
CEILING = "#222222"
CEILING_BAND = "#9fb3c8"
#: fixed colours for the controllers the paper compares; any other label gets the next free colour
CONTROLLER_COLOURS = {"nmpc": DCM, "nmpc-consistent": DCM, "nmpc-dominant": "#c0392b", "nmpc-reference": "#8e44ad",
                      "baseline": "#e67e22", "baseline-retimed": "#f5b041",
                      "ankle": COM}
_CYCLE = ("#17becf", "#bcbd22", "#7f7f7f", "#e377c2", "#8c564b", "#9467bd", "#ff7f0e", "#2ca02c")
#: strategy colours (attribution bars, overlay legends)
STRATEGY_COLOURS = {"ankle": "#2a9d3c", "hip": "#9467bd", "step_position": "#1f5fbf", "step_timing": "#17becf",
                    "residual": "#d62728", "pattern": "#b0b0b0"}
STRATEGY_LABELS = {"ankle": "ankle (p_c)", "hip": "hip (Jθ''/mg)", "step_position": "step position (δu)",
                   "step_timing": "step timing (δT)", "residual": "residual (δb)", "pattern": "pattern ripple"}


def controller_colours(names) -> dict:
    """label -> colour: the fixed ones for known controllers, a distinct cycle colour for the rest."""
    out, free = {}, iter(_CYCLE * 4)
    for n in names:
        out[n] = CONTROLLER_COLOURS.get(n) or next(free)
    return out
