"""What the full-body walks share: the LIPFM log channels they copy from the walker and the walk
summary (:func:`walk_summary`), for the Gazelle-like walk (``simulate.py``) and the humanoids'
(``humanoid_walk.py``)."""
from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np

from .. import _core, verdict


def lipfm_channels() -> List[str]:
    sim = _core.WalkingSimulation(_core.RobotParameters(), _core.GaitParameters(), [], _core.LoopSettings(),
                                  _core.NoReactionController())
    return list(sim.channels())


COPY_CHANNELS = ["t", "phase", "time_in_phase", "step_duration", "dcm_error_x", "dcm_error_y", "dcm_x", "dcm_y",
         "dcm_ref_x", "dcm_ref_y", "com_ref_x", "com_ref_y", "zmp_offset_x", "zmp_offset_y",
         "step_position_change_x", "step_position_change_y", "dcm_offset_change_x", "dcm_offset_change_y",
         "step_time_change", "hip_accel_cmd_roll", "hip_accel_cmd_pitch", "hip_accel_roll", "hip_accel_pitch",
         "cmp_x", "cmp_y", "zmp_x", "zmp_y", "next_foothold_x", "next_foothold_y", "left_foot_x", "left_foot_y",
         "left_foot_z", "right_foot_x", "right_foot_y", "right_foot_z", "support", "status", "sqp_iterations",
         "qp_iterations", "solve_time_us", "zmp_outside_support", "cmp_outside_support"]


def walk_summary(walker: Any, dist: Any, log: np.ndarray, rows: int, *, fell: bool, fall_time: Optional[float],
                 fall_reason: Optional[str], max_dcm_error: float, zmp_outside_ticks: int, cmp_outside_ticks: int,
                 first_cmp_outside_time: Optional[float], plant: str, model: str,
                 **extra: Any) -> Dict[str, Any]:
    """The summary of a full-body walk (the LIPFM summary's fields, the same ``recovered``), shared by
    the Gazelle-like walk (:func:`simulate_fullbody`) and the humanoids' (``humanoid_walk``);
    ``extra`` adds the plant's own fields (they may not replace the common ones)."""
    stats = walker.stats()
    impulse, planned = dist.applied_impulse(), dist.planned_impulse()
    summary: Dict[str, Any] = {
        "finished": bool(stats["finished"]) and not fell, "fell": fell, "push_complete": bool(dist.complete()),
        "came_to_rest": bool(stats["came_to_rest"]) and not fell, "standing_time_s": stats["standing_time_s"],
        "final_dcm_error_m": stats["final_dcm_error_m"], "planned_impulse_Ns": [float(planned[0]), float(planned[1])],
        "fall_time_s": fall_time, "fall_reason": fall_reason,
        "end_time_s": float(log[rows - 1, 0]) if rows else 0.0, "max_dcm_error_m": max_dcm_error, "ticks": rows,
        "controller_calls": stats["controller_calls"], "zmp_outside_support_ticks": zmp_outside_ticks,
        "cmp_outside_support_ticks": cmp_outside_ticks, "first_cmp_outside_support_time_s": first_cmp_outside_time,
        "status_counts": stats["status_counts"], "applied_impulse_Ns": [float(impulse[0]), float(impulse[1])],
        "push_start_time_s": dist.first_start_time(), "max_solve_time_us": stats["max_solve_time_us"],
        "phase_start_times_s": stats["phase_start_times_s"], "plant": plant, "model": model,
    }
    clash = sorted(set(extra) & set(summary))
    if clash:
        raise ValueError(f"walk_summary: extra fields {clash} would replace common ones")
    summary.update(extra)
    summary["recovered"] = verdict.recovered(summary)  # the same definition as the LIPFM walk
    return summary


class TouchdownTracker:
    """Per touchdown (the walker's single support ends), the landed sole against the walker's
    target of the last swing tick: planar position error [m] and heading error [rad] (the sole's
    measured yaw minus the walker's landing heading, wrapped). Feed ``update`` once per tick,
    before the physics step, with the walker's targets and the soles' measured centres/headings."""

    def __init__(self) -> None:
        self.position_errors: List[float] = []
        self.yaw_errors: List[float] = []
        self._support = 0
        self._target = np.zeros(2)
        self._target_yaw = 0.0

    def update(self, support: int, target_xy: np.ndarray, foot_yaws: Any, sole_xy: Any, sole_yaws: Any) -> None:
        """support: the walker's (0 double, 1 left, 2 right); foot_yaws: its (left, right) headings;
        sole_xy/sole_yaws: the measured (left, right) sole centres / headings."""
        if self._support != 0 and support != self._support:
            k = 1 if self._support == 1 else 0  # the swing foot of the ending single support
            self.position_errors.append(float(np.hypot(*(np.asarray(sole_xy[k][:2]) - self._target))))
            d = float(sole_yaws[k]) - self._target_yaw
            self.yaw_errors.append(float(np.arctan2(np.sin(d), np.cos(d))))
        if support != 0:
            self._target[:] = target_xy
            self._target_yaw = float(foot_yaws[1 if support == 1 else 0])
        self._support = support

    def summary(self) -> Dict[str, Any]:
        p, y = np.array(self.position_errors), np.abs(np.array(self.yaw_errors))
        return {"touchdowns": len(p),
                "foothold_error_rms_m": float(np.sqrt(np.mean(p ** 2))) if len(p) else None,
                "foothold_error_max_m": float(np.max(p)) if len(p) else None,
                "foothold_yaw_error_rms_rad": float(np.sqrt(np.mean(y ** 2))) if len(y) else None,
                "foothold_yaw_error_max_rad": float(np.max(y)) if len(y) else None}
