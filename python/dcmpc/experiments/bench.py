"""``dcmpc bench``: NMPC solve time, iterations and heap allocations per solve, per horizon.

Two measurements per horizon H (docs/benchmarks.md):

(a) ``walk``: the per-tick controller wall time that the walking loop logs (``solve_time_us``)
    over the default pushed walk (200 N forward for 0.05 s at the start of step 2), ``repeats``
    walks;
(b) ``replay`` (the headline numbers): a recorded set of nominal and pushed problems (every
    ``every``-th controller call of a nominal walk and of pushed walks: 470 N forward, 320 N +y,
    320 N -y) replayed ``repeats`` times with ``_core.bench_controller``: all problems are
    converted to C++ inputs first, then ``compute()`` is timed alone, in order, as a warm-started
    sequence (the controller is reset before each repeat). Consecutive recorded problems are
    ``every`` ticks apart, so the warm start is a little worse than in the loop.

Allocations per solve come from ``libdcmpc_alloc_counter.so`` (installed next to the extension):
on Linux the command re-executes itself once with ``LD_PRELOAD`` set to it (environment flag
``DCMPC_BENCH_PRELOADED`` avoids loops); without it ``allocations_per_solve`` is null and
``allocations_reason`` says why. Nothing is pinned to a core; the machine's core count and load
average are reported with the numbers. Times are never compared against anything here.
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from .. import _core

PRELOAD_FLAG = "DCMPC_BENCH_PRELOADED"
COUNTER_LIBRARY = "libdcmpc_alloc_counter.so"
DEFAULT_HORIZONS = (10, 15, 20)
#: (push force [N], step, time in step [s]) of the recorded walks; (0, 0) = nominal walk
RECORDED_WALKS = (((0.0, 0.0), 2, 0.0), ((470.0, 0.0), 2, 0.0), ((0.0, 320.0), 2, 0.1), ((0.0, -320.0), 3, 0.2))
#: the second replay set, pushes near the ceiling: 95 % of the 21-point max-push map's largest
#: pushes (benchmarks/straight_map.py; +x at t = 0 and 0.4 s, +y at 0.4 s, -y at 0.5 s of the 2nd step)
CEILING_WALKS = (((560.0, 0.0), 2, 0.0), ((840.0, 0.0), 2, 0.4), ((0.0, 620.0), 2, 0.4), ((0.0, -520.0), 2, 0.5))
REPLAY_SETS = {"reference": RECORDED_WALKS, "ceiling": CEILING_WALKS}
WALK_PUSH = {"force": [200.0, 0.0], "duration": 0.05, "step": 2, "time": 0.0}
STATUS_NAMES = {i: _core_name for i, _core_name in enumerate(("ok", "iteration_cap", "qp_failure", "invalid_input", "time_budget_exceeded"))}


def counter_library() -> Optional[str]:
    """Path of the installed LD_PRELOAD allocation counter, or None."""
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), COUNTER_LIBRARY)
    return path if os.path.isfile(path) else None


def reexec_with_counter(argv: Sequence[str]) -> Optional[int]:
    """On Linux, run ``python -m dcmpc bench argv`` once more with the counter preloaded and return
    its exit code; None when that is not possible or already done (then measure in-process)."""
    lib = counter_library()
    if os.environ.get(PRELOAD_FLAG) or not sys.platform.startswith("linux") or lib is None:
        return None
    env = dict(os.environ)
    env[PRELOAD_FLAG] = "1"
    env["LD_PRELOAD"] = lib + (":" + env["LD_PRELOAD"] if env.get("LD_PRELOAD") else "")
    return subprocess.call([sys.executable, "-m", "dcmpc", "bench", *argv], env=env)


def allocation_status() -> Optional[str]:
    """None when allocations are counted in this process, else the reason why not."""
    if _core.allocation_count() >= 0:
        return None
    if not sys.platform.startswith("linux"):
        return f"allocation counter is Linux-only (platform {sys.platform})"
    if counter_library() is None:
        return f"{COUNTER_LIBRARY} is not installed next to the extension"
    if os.environ.get(PRELOAD_FLAG):
        return f"{COUNTER_LIBRARY} was preloaded but its counter was not found (LD_PRELOAD ignored?)"
    return f"{COUNTER_LIBRARY} not preloaded (run through `dcmpc bench`, which sets LD_PRELOAD)"


def machine() -> Dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "load_average_1_5_15": list(load) if load else None, "pinned": False}


def _stats(t: np.ndarray) -> Dict[str, Any]:
    """Pooled median/p90/p99/max of t (repeats x calls) and the spread of the per-repeat values."""
    per = [(float(np.median(r)), float(np.percentile(r, 90)), float(np.percentile(r, 99)), float(np.max(r)))
           for r in t]
    flat = t.ravel()
    return {"median_us": float(np.median(flat)), "p90_us": float(np.percentile(flat, 90)),
            "p99_us": float(np.percentile(flat, 99)), "max_us": float(np.max(flat)),
            "median_spread_us": [min(p[0] for p in per), max(p[0] for p in per)],
            "p99_spread_us": [min(p[2] for p in per), max(p[2] for p in per)],
            "max_spread_us": [min(p[3] for p in per), max(p[3] for p in per)]}


#: further [controller] keys for every measurement of a bench() call (dcmpc bench --set KEY=VALUE)
_EXTRA: Dict[str, Any] = {}


def _controller_table(horizon: int, variant: str, backend: str, preset: Optional[str] = None) -> Dict[str, Any]:
    table = {"type": "nmpc", "variant": variant, "qp_backend": backend, "horizon": horizon, **_EXTRA}
    if preset is not None:
        table["preset"] = preset
    return table


def record_set(horizon: int, variant: str = "consistent", backend: str = "riccati", every: int = 20,
               preset: Optional[str] = None, replay_set: str = "reference") -> List[dict]:
    """The recorded problems of REPLAY_SETS[replay_set] (reference: RECORDED_WALKS, nominal +
    pushed; ceiling: CEILING_WALKS), in walk order."""
    from ..recording import record_problems

    if replay_set not in REPLAY_SETS:
        raise ValueError(f"bench.replay_set must be one of {sorted(REPLAY_SETS)}, got {replay_set!r}")
    problems: List[dict] = []
    for force, step, time_s in REPLAY_SETS[replay_set]:
        scenario = {"controller": _controller_table(horizon, variant, backend, preset),
                    "push": {"force": list(force), "duration": 0.05, "step": step, "time": time_s}}
        problems.extend(record_problems(scenario, every=every).problems)
    return problems


def bench_walk(horizon: int, variant: str, backend: str, repeats: int, preset: Optional[str] = None,
               predictive_prepare: bool = False) -> Dict[str, Any]:
    """(a) per-tick solve time logged by the loop over the default pushed walk."""
    from ..simulation import simulate

    times, sqp, qp, recovered = [], [], [], []
    table = _controller_table(horizon, variant, backend, preset)
    if predictive_prepare:
        table["predictive_prepare"] = True
    for _ in range(repeats):
        result = simulate({"controller": dict(table), "push": dict(WALK_PUSH)})
        calls = result.controller_calls()
        times.append(np.asarray(result["solve_time_us"])[calls])
        sqp.append(np.asarray(result["sqp_iterations"])[calls])
        qp.append(np.asarray(result["qp_iterations"])[calls])
        recovered.append(bool(result.recovered))
    n = min(len(t) for t in times)  # equal unless a repeat fell at a different tick
    out = _stats(np.array([t[:n] for t in times]))
    s, q = np.concatenate(sqp), np.concatenate(qp)
    out.update({"calls_per_walk": n, "recovered": all(recovered), "sqp_iterations_median": float(np.median(s)),
                "sqp_iterations_max": int(s.max()), "qp_iterations_median": float(np.median(q)),
                "qp_iterations_max": int(q.max())})
    return out


def bench_replay(horizon: int, variant: str, backend: str, repeats: int, every: int = 20,
                 preset: Optional[str] = None, predictive_prepare: bool = False,
                 replay_set: str = "reference") -> Dict[str, Any]:
    """(b) replay of the recorded set through _core.bench_controller (recorded with the default
    controller; ``predictive_prepare`` applies to the controller that is timed)."""
    from ..controllers.nmpc.solver import NMPC

    problems = record_set(horizon, variant, backend, every, preset, replay_set)
    args = () if preset is None else (preset,)
    controller = NMPC(*args, variant=variant, qp_backend=backend, horizon=horizon,
                      **{"predictive_prepare": predictive_prepare, **_EXTRA}).controller
    r = _core.bench_controller(controller, problems, repeats)
    out = _stats(np.asarray(r["time_us"]))
    if r["split"]:  # the NMPC's real-time-iteration split (prepare before the measurement, feedback after)
        fb = _stats(np.asarray(r["feedback_us"]))
        out["feedback"] = {"median_us": fb["median_us"], "p99_us": fb["p99_us"],
                           "median_spread_us": fb["median_spread_us"], "p99_spread_us": fb["p99_spread_us"],
                           "prepare_median_us": float(np.median(np.asarray(r["prepare_us"]))),
                           "median_ratio_to_full_call": fb["median_us"] / out["median_us"]}
    s, q, st = np.asarray(r["sqp_iterations"]), np.asarray(r["qp_iterations"]), np.asarray(r["status"])
    out.update({"problems": len(problems), "sqp_iterations_median": float(np.median(s)),
                "sqp_iterations_max": int(s.max()), "qp_iterations_median": float(np.median(q)),
                "qp_iterations_max": int(q.max()),
                "status_counts": {STATUS_NAMES.get(int(k), str(k)): int(v)
                                  for k, v in zip(*np.unique(st[0], return_counts=True))}})
    if r["allocations_measured"]:
        a = np.asarray(r["allocations"])
        # the first call after reset() is counted too; report the worst call and the total
        out.update({"allocations_per_solve": int(a.max()), "allocations_total": int(a.sum()),
                    "calls_that_allocated": int(np.count_nonzero(a))})
    else:
        out.update({"allocations_per_solve": None, "allocations_total": None, "calls_that_allocated": None})
    return out


def bench(horizons: Sequence[int] = DEFAULT_HORIZONS, variant: str = "consistent", backend: str = "riccati",
          repeats: int = 5, every: int = 20, walk: bool = True, preset: Optional[str] = None,
          predictive_prepare: bool = False,
          extra: Optional[Mapping[str, Any]] = None, replay_set: str = "reference") -> List[Dict[str, Any]]:
    """One row per horizon: the replay numbers at top level, the loop numbers under ``walk``
    (``preset``: the NMPC preset, default flat-foot; ``predictive_prepare``: the controller's
    option of that name; ``extra``: further [controller] keys, e.g. ``{"terminal_capture": True}``;
    ``replay_set``: "reference" or "ceiling", the second set with pushes near the ceiling)."""
    _EXTRA.clear()
    _EXTRA.update(extra or {})
    reason = allocation_status()
    rows = []
    for H in horizons:
        rep = bench_replay(H, variant, backend, repeats, every, preset, predictive_prepare, replay_set)
        row: Dict[str, Any] = {"horizon": H, "variant": variant, "backend": backend, "repeats": repeats,
                               "preset": preset or "flat-foot", "predictive_prepare": predictive_prepare,
                               "controller_keys": dict(_EXTRA), "replay_set": replay_set,
                               "source": f"replay of {rep['problems']} recorded problems (every {every}th call of "
                                         + ("1 nominal + 3 pushed walks)" if replay_set == "reference"
                                            else "4 walks pushed near the ceiling)"), **rep}
        if reason is not None:
            row["allocations_reason"] = reason
        if walk:
            row["walk"] = bench_walk(H, variant, backend, repeats, preset, predictive_prepare)
            row["sqp_iterations_max"] = max(row["sqp_iterations_max"], row["walk"]["sqp_iterations_max"])
        row["machine"] = machine()
        rows.append(row)
    return rows


def format_row(row: Dict[str, Any]) -> str:
    alloc = row["allocations_per_solve"]
    alloc_text = f"{alloc}" if alloc is not None else f"n/a ({row.get('allocations_reason', '')})"
    mode = ", predictive prepare" if row.get("predictive_prepare") else ""
    lines = [f"H = {row['horizon']:2d} ({row['variant']}, {row['backend']}{mode}): replay of {row['problems']} problems x "
             f"{row['repeats']}: median {row['median_us']:.1f} us, p90 {row['p90_us']:.1f}, p99 {row['p99_us']:.1f}, "
             f"max {row['max_us']:.1f} (medians {row['median_spread_us'][0]:.1f}-{row['median_spread_us'][1]:.1f}, "
             f"p99s {row['p99_spread_us'][0]:.1f}-{row['p99_spread_us'][1]:.1f}); SQP median "
             f"{row['sqp_iterations_median']:g} max {row['sqp_iterations_max']}, QP median "
             f"{row['qp_iterations_median']:g} max {row['qp_iterations_max']}; allocations per solve {alloc_text}"]
    fb = row.get("feedback")
    if fb:
        lines.append(f"        feedback phase (after prepare, median {fb['prepare_median_us']:.1f} us): median "
                     f"{fb['median_us']:.1f} us, p99 {fb['p99_us']:.1f} (medians {fb['median_spread_us'][0]:.1f}-"
                     f"{fb['median_spread_us'][1]:.1f}, p99s {fb['p99_spread_us'][0]:.1f}-{fb['p99_spread_us'][1]:.1f}); "
                     f"{100.0 * fb['median_ratio_to_full_call']:.0f} % of the full call's median")
    w = row.get("walk")
    if w:
        lines.append(f"        default pushed walk ({w['calls_per_walk']} calls x {row['repeats']}, "
                     f"{'recovered' if w['recovered'] else 'FELL'}): median {w['median_us']:.1f} us, p90 "
                     f"{w['p90_us']:.1f}, p99 {w['p99_us']:.1f}, max {w['max_us']:.1f} (medians "
                     f"{w['median_spread_us'][0]:.1f}-{w['median_spread_us'][1]:.1f}); SQP max "
                     f"{w['sqp_iterations_max']}, QP max {w['qp_iterations_max']}")
    return "\n".join(lines)


def machine_line(m: Dict[str, Any]) -> str:
    load = m["load_average_1_5_15"]
    load_text = f", load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}" if load else ""
    return f"machine: {m['cpus']} cores ({m['processor']}, {m['platform']}), nothing pinned{load_text}"
