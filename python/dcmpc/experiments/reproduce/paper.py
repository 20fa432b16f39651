"""The paper's published numbers (Sec. IV-V of "Seamless Reaction Strategy for Bipedal Locomotion
Exploiting Real-Time NMPC"), each with where it is stated. Fig. 4's curves exist only as a plot,
so they are not numbers here; the map is compared against the ceiling instead.
"""
from __future__ import annotations

from typing import Dict

#: name -> (value, unit, source)
PAPER: Dict[str, tuple] = {
    "forward_push_Ns": (23.5, "N s", "Fig. 3(a) / Sec. IV-A: 470 N x 0.05 s at the start of the 2nd step, recovered"),
    "side_push_Ns": (16.0, "N s", "Fig. 3(b) / Sec. IV-A: 320 N x 0.05 s at the start of the 2nd step, recovered"),
    "no_step_timing_Ns": (20.5, "N s", "Sec. IV-B: dT bounds set to 0, max forward push 410 N x 0.05 s"),
    "no_step_timing_change_pct": (-13.6, "%", "Sec. IV-B: 23.5 -> 20.5 N s"),
    "point_foot_Ns": (14.5, "N s", "Fig. 6: point foot, stride 0.1 m, 290 N x 0.05 s at 0.4 s of the 2nd step"),
    "fig5_push_Ns": (10.0, "N s", "Fig. 5: 200 N x 0.05 s, walking in place, four weight presets, all recovered"),
    "hardware_push_Ns": (16.8, "N s", "Fig. 7-8: measured push on Gazelle, peak 348.1 N over 0.174 s"),
    "solve_time_mean_us": (124.8, "us", "Sec. V: mean NMPC solve time on hardware, H = 10, 3.5 GHz PC, qpSWIFT"),
}

PUSH_DURATION_S = 0.05  #: the paper's rectangular push duration


def value(name: str) -> float:
    return float(PAPER[name][0])
