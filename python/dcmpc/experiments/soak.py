"""``dcmpc soak``: many random pushes through the NMPC and the baseline, checking the controller's
promises on every tick of every walk (docs/sweeps.md, "The soak").

Each run draws, from a seeded generator (so a run is reproducible from its params alone):
controller (nmpc with a random preset of ``NMPC_PRESETS`` and variant, or baseline), push
impulse uniform in [0, 40] N s (the largest recovered pushes are about 30 N s) over a duration
uniform in [0.01, 0.2] s (force = impulse / duration), direction uniform on the circle, step in
[0, number_of_steps] (the last step included), start time in [0, step_duration).

Per walk it checks: no exception; every logged signal finite; every command within its limit
(|p_c| <= zmp_offset_max in single support and inside the support region in double support,
|delta u| <= step_position_change_max, delta T in [min, max], |hip output| <= hip_accel_max (1e-6
rad/s^2: the output is recovered from the log as command minus the return PD), applied hip within
the torso limit; tolerance 1e-9 m, s or rad/s^2); heap allocations during the
whole ``run()`` of the loop (counted when ``libdcmpc_alloc_counter.so`` is preloaded: ``dcmpc soak``
sets ``LD_PRELOAD`` for its workers); the status counts; recovered (:mod:`dcmpc.verdict`), fallen, push
incomplete or not at rest; the worst solve time.
"""
from __future__ import annotations

import math
import os
import random
import sys
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

import numpy as np

from .. import verdict
from ..controllers import limited_parameters
from ..sweep import Point

NMPC_PRESETS = ("flat-foot", "point-foot", "fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing",
                "experiment")
IMPULSE_MAX_NS = 40.0
DURATION_RANGE_S = (0.01, 0.2)
TOLERANCE = 1e-9


def soak_points(runs: int, seed: int = 0) -> List[Point]:
    """``runs`` random pushes (half nmpc, half baseline, interleaved), reproducible from ``seed``."""
    rng = random.Random(seed)
    pts = []
    for i in range(runs):
        controller = "nmpc" if i % 2 == 0 else "baseline"
        angle = rng.uniform(-math.pi, math.pi)
        duration = round(rng.uniform(*DURATION_RANGE_S), 3)
        force = rng.uniform(0.0, IMPULSE_MAX_NS) / duration
        params: Dict[str, Any] = {
            "run": i, "seed": seed, "controller": controller,
            "force": [round(force * math.cos(angle), 3), round(force * math.sin(angle), 3)],
            "step": rng.randint(0, 8), "time_s": round(rng.uniform(0.0, 0.699), 3), "duration": duration}
        if controller == "nmpc":
            params["preset"] = rng.choice(NMPC_PRESETS)
            params["variant"] = rng.choice(("consistent", "consistent", "reference"))
        pts.append(Point("soak", params, f"soak {i} {controller}"))
    return pts


def _limits(sc) -> Dict[str, Any]:
    """The limits the controller was built with (``dcmpc.controllers.limited_parameters``)."""
    L = limited_parameters(sc).limits
    return {"zmp_offset_max": tuple(L.zmp_offset_max), "step_position_change_max": tuple(L.step_position_change_max),
            "hip_accel_max": tuple(L.hip_accel_max), "step_time_change_min": L.step_time_change_min,
            "step_time_change_max": L.step_time_change_max}


def violations(signals: Mapping[str, np.ndarray], limits: Mapping[str, Any], torso: Mapping[str, Any],
               return_pd: bool, hip_bound_on_total: bool, half_foot: Sequence[float] = (0.0, 0.0)) -> Dict[str, int]:
    """Ticks on which a command exceeds its limit, per command (0 everywhere = the promise holds).

    The logged ``hip_accel_cmd`` is the controller's output plus the loop's return-to-upright PD
    (``-kp theta - kd theta'``). Each controller bounds what it optimises: the NMPC its output
    (the log minus the PD), the baseline the total torso acceleration (``hip_bound_on_total``;
    docs/baseline.md); that is checked against ``hip_accel_max``, and the applied hip acceleration
    against the torso's ``accel_max``. The control ZMP's bound is ``zmp_offset_max`` in single support
    and the support region between the feet (``half_foot``: half the foot's length and width) in double
    support (``dcmpc::control_zmp_range``)."""
    out = {}
    double = signals["support"] == 0
    for axis, i in (("x", 0), ("y", 1)):
        pc = signals[f"zmp_offset_{axis}"]
        left, right, ref = signals[f"left_foot_{axis}"], signals[f"right_foot_{axis}"], signals[f"zmp_ref_{axis}"]
        lo = np.where(double, np.minimum(left, right) - half_foot[i] - ref, -limits["zmp_offset_max"][i])
        hi = np.where(double, np.maximum(left, right) + half_foot[i] - ref, limits["zmp_offset_max"][i])
        out[f"zmp_offset_{axis}"] = int(np.sum((pc < lo - TOLERANCE) | (pc > hi + TOLERANCE)))
        out[f"step_position_change_{axis}"] = int(np.sum(
            np.abs(signals[f"step_position_change_{axis}"]) > limits["step_position_change_max"][i] + TOLERANCE))
    for name, i in (("roll", 0), ("pitch", 1)):
        pd = (-torso["return_kp"] * signals[f"torso_{name}"] - torso["return_kd"] * signals[f"torso_rate_{name}"]
              if return_pd and not hip_bound_on_total else 0.0)
        out[f"hip_accel_output_{name}"] = int(np.sum(
            np.abs(signals[f"hip_accel_cmd_{name}"] - pd) > limits["hip_accel_max"][i] + 1e-6))
        out[f"hip_accel_applied_{name}"] = int(np.sum(
            np.abs(signals[f"hip_accel_{name}"]) > torso["accel_max"][i] + TOLERANCE))
    dT = signals["step_time_change"]
    out["step_time_change"] = int(np.sum((dT < limits["step_time_change_min"] - TOLERANCE)
                                         | (dT > limits["step_time_change_max"] + TOLERANCE)))
    return out


def soak_point(params: Mapping[str, Any]) -> Dict[str, Any]:
    """One soak walk (a sweep task): the checks of the module docstring."""
    from .. import _core
    from ..scenario import load_scenario
    from ..sweep.tasks import push_overrides

    sc = load_scenario(None, push_overrides(params))
    core = sc.core_parameters()
    ctrl = sc.build_controller(core)
    sim = _core.WalkingSimulation(core.robot, core.gait, core.pushes, core.settings, ctrl)
    before = _core.allocation_count()
    sim.run()
    after = _core.allocation_count()
    log = sim.log()
    signals = {name: log[:, j] for j, name in enumerate(sim.channels())}
    summary = sim.summary()
    calls = signals["solve_time_us"]
    return {
        "recovered": verdict.recovered(summary),
        "fell": bool(summary["fell"]),
        "push_complete": bool(summary["push_complete"]),
        "came_to_rest": bool(summary["came_to_rest"]),
        "ticks": int(summary["ticks"]),
        "non_finite_values": int(np.size(log) - np.count_nonzero(np.isfinite(log))),
        "limit_violations": violations(signals, _limits(sc), sc.robot["torso"], sc.simulation["torso_return_pd"],
                                       hip_bound_on_total=params["controller"] == "baseline",
                                       half_foot=(sc.robot["foot_length"] / 2.0, sc.robot["foot_width"] / 2.0)),
        "status_counts": {k: int(v) for k, v in summary["status_counts"].items()},
        "allocations": None if before < 0 else int(after - before),
        "_timing": {"max_solve_time_us": float(np.max(calls)) if len(calls) else 0.0},
    }


def report(records: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """Totals over soak records (``{"params", "result", "timing"}``)."""
    out: Dict[str, Any] = {"runs": len(records), "by_controller": {}}
    worst = (0.0, None)
    for rec in records:
        r, p = rec["result"], rec["params"]
        group = p["controller"] + ("-reference" if p.get("variant") == "reference" else "")
        c = out["by_controller"].setdefault(group, {"worst_solve_time_us": 0.0,
            "runs": 0, "recovered": 0, "fell": 0, "push_incomplete": 0, "not_at_rest": 0, "runs_with_non_finite": 0,
            "runs_with_limit_violation": 0,
            "runs_with_allocations": 0, "allocations_measured": 0, "status_counts": {}, "ticks": 0})
        c["runs"] += 1
        c["recovered"] += r["recovered"]
        c["fell"] += r["fell"]
        c["push_incomplete"] += not r.get("push_complete", True)
        c["not_at_rest"] += not r["fell"] and r.get("push_complete", True) and not r.get("came_to_rest", True)
        c["ticks"] += r["ticks"]
        c["runs_with_non_finite"] += r["non_finite_values"] > 0
        c["runs_with_limit_violation"] += any(v > 0 for v in r["limit_violations"].values())
        if r["allocations"] is not None:
            c["allocations_measured"] += 1
            c["runs_with_allocations"] += r["allocations"] > 0
        for k, v in r["status_counts"].items():
            c["status_counts"][k] = c["status_counts"].get(k, 0) + v
        t = rec.get("timing", {}).get("max_solve_time_us", 0.0)
        c["worst_solve_time_us"] = max(c["worst_solve_time_us"], t)
        if t > worst[0]:
            worst = (t, p)
    out["worst_solve_time_us"] = worst[0]
    out["worst_solve_time_run"] = worst[1]
    return out


def promises_hold(rep: Mapping[str, Any], failed: int) -> bool:
    """No crash, no non-finite value, no command outside its limit, no allocation (when measured)."""
    return failed == 0 and all(c["runs_with_non_finite"] == 0 and c["runs_with_limit_violation"] == 0
                               and c["runs_with_allocations"] == 0 for c in rep["by_controller"].values())


def preload_counter() -> bool:
    """Put the allocation counter into ``LD_PRELOAD`` for worker processes started from now on."""
    from .bench import counter_library

    lib = counter_library()
    if lib is None or not sys.platform.startswith("linux"):
        return False
    current = os.environ.get("LD_PRELOAD", "")
    if lib not in current.split(":"):
        os.environ["LD_PRELOAD"] = lib + (":" + current if current else "")
    return True


RESULTS_FILE = "soak.jsonl"


def run_soak(out_dir: str, runs: int, seed: int = 0, *, workers: Optional[int] = None,
             scheduler: Optional[str] = None, resume: bool = False,
             progress: Optional[Callable[[str], None]] = None) -> Dict[str, Any]:
    """``dcmpc soak``: the sweep of :func:`soak_points` into ``out_dir/soak.jsonl`` and its report
    (``soak.json``); returns the report. ``allocations_counted`` is true only when every run's heap
    allocations were counted (worker processes with the preloaded counter; not with ``workers=0``)."""
    from ..atomic import write_json
    from ..outdir import check_out_dir, make_out_dir
    from ..sweep import Backend, folder_lock, run_sweep

    out_dir = check_out_dir(out_dir)
    preload_counter()  # the workers started below count heap allocations
    with Backend(workers, scheduler) as backend:  # a scheduler is reached (or refused) before anything is written
        make_out_dir(out_dir)
        with folder_lock(out_dir):
            res = run_sweep(soak_points(runs, seed), os.path.join(out_dir, RESULTS_FILE), backend=backend,
                            resume=resume, progress=progress)
            rep = report([res.records[i] for i in res.order if i in res.records])
            counted = sum(c["allocations_measured"] for c in rep["by_controller"].values())
            rep.update(failed_runs=len(res.failed), wall_time_s=res.wall_time_s, seed=seed,
                       allocations_counted=rep["runs"] > 0 and counted == rep["runs"])
            rep["promises_hold"] = promises_hold(rep, len(res.failed))
            write_json(os.path.join(out_dir, "soak.json"), rep)
    return rep
