"""What ``dcmpc reproduce`` computes: the grids of the Fig. 4 map, the ceiling, the ablations and
the attribution runs, as sweep points (full run, or the reduced ``--quick`` grid for CI).

Walk set-ups (paper Sec. IV): the default walk (stride 0.15 m, 0.7 s phases) pushed in the 2nd
step for Figs. 3-4; walking in place for Figs. 5 and 8; stride 0.1 m with 0.6 s phases for the
point foot (Fig. 6: the push at 0.4 s of the 2nd step is t = 2.199 s, i.e. 0.6 s phases).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from ...sweep import Point
from .paper import PUSH_DURATION_S

DIRECTIONS: Dict[str, Tuple[float, float]] = {"+x": (1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}
PUSH_STEP = 2

#: map controllers: label -> max_push params
#: The walker's reference retimed at a changed step time (simulation.retimed_reference; the dominant preset's).
RETIMED = {"simulation.retimed_reference": True}

CONTROLLERS: Dict[str, Dict[str, Any]] = {
    "nmpc": {"controller": "nmpc", "variant": "consistent"},  # Table I flat foot (the default), as the paper
    # not Table I: flat foot + disturbance feedforward + retimed reference (docs/gap.md)
    "nmpc-dominant": {"controller": "nmpc", "variant": "consistent", "preset": "flat-foot-dominant"},
    "nmpc-reference": {"controller": "nmpc", "variant": "reference"},
    "baseline": {"controller": "baseline"},
    # the baseline in the dominant preset's walker: the comparison in the same walker
    "baseline-retimed": {"controller": "baseline", "overrides": dict(RETIMED)},
    "ankle": {"controller": "ankle"},
}

POINT_FOOT_GAIT = {"gait.step_length": 0.1, "gait.step_duration": 0.6}
IN_PLACE_GAIT = {"gait.step_length": 0.0}


@dataclass(frozen=True)
class Plan:
    """The grids. ``times``: push timings [s] into the 2nd step; ``resolution``: force grid [N]."""

    quick: bool
    times: Tuple[float, ...]
    map_controllers: Tuple[str, ...]
    reference_times: Tuple[float, ...]       # nmpc-reference is run at these timings (forward and side)
    ablation_times: Tuple[float, ...]        # forward, step timing disabled
    point_foot_times: Tuple[float, ...]
    attribution_controllers: Tuple[str, ...]
    resolution: float = 10.0
    duration: float = PUSH_DURATION_S
    attribution_fraction: float = 0.9        # attribution runs push at this fraction of the max push

    def settings(self) -> Dict[str, Any]:
        """The grid as JSON data (for the run's manifest)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    # -- points ---------------------------------------------------------------------------------
    def map_points(self) -> List[Point]:
        pts = []
        for label in self.map_controllers:
            times = self.reference_times if label == "nmpc-reference" else self.times
            for d, vec in DIRECTIONS.items():
                for t in times:
                    pts.append(self._max_push(label, d, t))
        return pts

    def ceiling_points(self) -> List[Point]:
        limits_of = {"controller.type": "nmpc", "controller.preset": "flat-foot"}  # the map's NMPC limits
        return [Point("ceiling", {"overrides": limits_of, "direction": list(vec), "step": PUSH_STEP, "time_s": t,
                                  "duration": self.duration}, f"ceiling {d} t={t:.1f}")
                for d, vec in DIRECTIONS.items() for t in self.times]

    def ablation_points(self) -> List[Point]:
        pts = []
        for label in ("nmpc", "nmpc-reference"):
            for t in self.ablation_times:
                pts.append(self._max_push(label, "+x", t, disable=["step-timing"]))
        return pts

    def point_foot_points(self) -> List[Point]:
        return [Point("max_push", {"controller": "nmpc", "preset": "point-foot", "direction": [1.0, 0.0],
                                   "step": PUSH_STEP, "time_s": t, "duration": self.duration,
                                   "resolution": self.resolution, "overrides": dict(POINT_FOOT_GAIT)},
                      f"point-foot +x t={t:.1f}") for t in self.point_foot_times]

    def phase_one(self) -> List[Point]:
        """Everything that does not depend on another point's result."""
        return self.map_points() + self.ceiling_points() + self.ablation_points() + self.point_foot_points()

    def attribution_points(self, max_force: Mapping[Tuple[str, str, float], Optional[float]]) -> List[Point]:
        """Runs at ``attribution_fraction`` x the controller's max push (rounded to the grid)."""
        pts = []
        for label in self.attribution_controllers:
            for d, vec in DIRECTIONS.items():
                for t in self.times:
                    best = max_force.get((label, d, t))
                    if not best:
                        continue
                    force = round(self.attribution_fraction * best / self.resolution) * self.resolution
                    params = dict(CONTROLLERS[label], direction=list(vec), step=PUSH_STEP, time_s=t,
                                  duration=self.duration, force=force)
                    pts.append(Point("attribution", params, f"attribution {label} {d} t={t:.1f} {force:.0f} N"))
        return pts

    def _max_push(self, label: str, direction: str, t: float, disable: Optional[Sequence[str]] = None) -> Point:
        params = dict(CONTROLLERS[label], direction=list(DIRECTIONS[direction]), step=PUSH_STEP, time_s=t,
                      duration=self.duration, resolution=self.resolution)
        if disable:
            params["disable"] = list(disable)
        name = f"{label}{' no ' + '+'.join(disable) if disable else ''} {direction} t={t:.1f}"
        return Point("max_push", params, name)


def make_plan(quick: bool) -> Plan:
    if quick:  # four timings (a curve, not a line), every map controller on the same ones
        times = (0.0, 0.2, 0.4, 0.6)
        return Plan(quick=True, times=times, map_controllers=("nmpc", "nmpc-dominant", "baseline", "baseline-retimed", "ankle",
                                                                "nmpc-reference"),
                    reference_times=times, ablation_times=(0.0,), point_foot_times=(0.4,),
                    attribution_controllers=("nmpc",))
    times = tuple(round(0.1 * k, 1) for k in range(7))
    return Plan(quick=False, times=times, map_controllers=tuple(CONTROLLERS), reference_times=times,
                ablation_times=times, point_foot_times=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
                attribution_controllers=("nmpc", "baseline"))
