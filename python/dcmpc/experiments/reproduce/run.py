"""``reproduce(out_dir)``: every claim of the paper's Sec. IV-V, computed, compared and plotted.

Order of work (each step writes its files as soon as it is done, atomically):
1. sweep, phase 1 (Dask): the Fig. 4 max-push map (controllers x directions x timings), the
   ceiling at the same points, the dT ablation and the point-foot maximum -> ``sweep.jsonl``;
2. sweep, phase 2: the attribution runs (each at a fraction of its point's max push);
3. the single walks of Figs. 3, 5, 6, 8 and the paper-force checks (in this process);
4. ``results.json`` (everything, machine-readable), ``results.md`` (paper vs ours, per figure)
   and the figures.

``resume=True`` reuses every point already in ``sweep.jsonl`` (a killed run loses at most the
points in flight); the single walks are cheap and always recomputed.
"""
from __future__ import annotations

import os
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

from ...version import __version__
from ...atomic import atomic_open, write_json
from ...presets.profiles import fig8_profile_path
from ...simulation import simulate
from ...outdir import check_out_dir, make_out_dir
from ...sweep import Backend, folder_lock, run_sweep
from ...sweep.engine import SweepResult
from ...errors import ScenarioError
from ..attribution import attribute
from . import manifest, runs
from .plan import DIRECTIONS, PUSH_STEP, Plan, make_plan
from .report import comparisons, markdown

SWEEP_FILE = "sweep.jsonl"


def _describe(point, result: Dict[str, Any]) -> str:
    if point.task in ("max_push", "ceiling"):
        f = result.get("max_force_N")
        return f"{point.label}: {f:.0f} N" + (" (capped)" if result.get("capped") else "")
    if point.task == "attribution":
        return f"{point.label}: {'recovered' if result.get('recovered') else 'fell'}"
    return point.label


def _map_records(plan: Plan, sweep: SweepResult) -> Tuple[List[Dict[str, Any]], List[Dict[str, Any]]]:
    """(controller records, ceiling records) of the Fig. 4 map, in plan order."""
    ctrl, ceil = [], []
    for p in plan.map_points() + plan.ablation_points():
        r = sweep.result(p)
        if r is None:
            continue
        label = p.label.rsplit(" ", 2)[0]  # "nmpc no step-timing +x t=0.0" -> "nmpc no step-timing"
        ctrl.append({"controller": label, "direction": _direction_label(p.params["direction"]),
                     "time_s": p.params["time_s"], "max_force_N": r["max_force_N"], "nominal_impulse_Ns": r["nominal_impulse_Ns"],
                     "capped": r["capped"], "evaluations": r["evaluations"]})
    for p in plan.ceiling_points():
        r = sweep.result(p)
        if r is not None:
            ceil.append({"controller": "ceiling", "direction": _direction_label(p.params["direction"]),
                         "time_s": p.params["time_s"], "max_force_N": r["max_force_N"],
                         "nominal_impulse_Ns": r["nominal_impulse_Ns"], "capped": bool(r.get("capped", False)),
                         "details": {k: v for k, v in r.items() if k not in ("max_force_N", "nominal_impulse_Ns")}})
    return ctrl, ceil


def _direction_label(vec) -> str:
    for name, d in DIRECTIONS.items():
        if list(d) == list(vec):
            return name
    return f"[{vec[0]}, {vec[1]}]"


def _walk_record(name: str, result) -> Dict[str, Any]:
    s = result.summary()
    keep = ("recovered", "fell", "fall_time_s", "max_dcm_error_m", "applied_impulse_Ns", "push_start_time_s",
            "solve_time_us", "max_sqp_iterations", "max_qp_iterations", "status_counts")
    rec = {"name": name, **{k: s[k] for k in keep if k in s}}
    calls = result.controller_calls()
    if calls.any():
        t = result.signals["solve_time_us"][calls]
        rec["solve_time_mean_us"] = float(t.mean())
    return rec


def reproduce(out_dir: str, *, quick: bool = False, workers: Optional[int] = None, scheduler: Optional[str] = None,
              resume: bool = False, figures: bool = True,
              progress: Optional[Callable[[str], None]] = None) -> Dict[str, Any]:
    """Run everything and write ``results.json``, ``results.md``, the figures and ``sweep.jsonl``
    into ``out_dir``. Returns the results dict.

    The folder is locked for the whole run (one run per folder, :func:`dcmpc.sweep.folder_lock`);
    both sweep phases share one Dask cluster.

    Raises:
        ScenarioError: bad arguments, an unusable ``out_dir``, a scheduler that cannot be reached,
            ``sweep.jsonl`` exists and ``resume`` is False (or it is damaged: ``dcmpc reproduce --repair``),
            the folder is in use by another run, or a write failed (full disk).
    """
    out_dir = check_out_dir(out_dir)
    with Backend(workers, scheduler) as backend:  # a scheduler is reached (or refused) before anything is written
        make_out_dir(out_dir)
        with folder_lock(out_dir):
            return _reproduce(out_dir, quick, backend, resume, figures, progress or (lambda line: None))


def _reproduce(out_dir: str, quick: bool, backend: Backend, resume: bool, figures: bool,
               say: Callable[[str], None]) -> Dict[str, Any]:
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    plan = make_plan(quick)
    run_manifest = manifest.make({"quick": quick, "plan": plan.settings()})
    try:
        out_dir, resume, decision = manifest.choose_folder(os.fspath(out_dir), run_manifest, resume)
    except ValueError as exc:
        raise ScenarioError("resume", str(exc)) from exc
    if decision:
        say(f"reproduce: {decision}")
    os.makedirs(out_dir, exist_ok=True)
    manifest.write(out_dir, run_manifest)
    sweep_path = os.path.join(out_dir, SWEEP_FILE)

    say(f"reproduce: phase 1 — Fig. 4 map, ceiling, ablations ({len(plan.phase_one())} points)")
    sweep = run_sweep(plan.phase_one(), sweep_path, backend=backend, resume=resume, progress=say, describe=_describe)
    ctrl_records, ceil_records = _map_records(plan, sweep)
    best = {(r["controller"], r["direction"], r["time_s"]): r["max_force_N"] for r in ctrl_records}
    attribution_points = plan.attribution_points(best)
    say(f"reproduce: phase 2 — strategy attribution ({len(attribution_points)} runs)")
    sweep2 = run_sweep(attribution_points, sweep_path, backend=backend, resume=True, progress=say,
                       describe=_describe)
    attribution = []
    for p in attribution_points:
        r = sweep2.result(p)
        if r is not None:
            attribution.append({"controller": p.params["controller"] + ("" if p.params.get("variant", "consistent")
                                                                         == "consistent" else "-reference"),
                                "direction": _direction_label(p.params["direction"]), "time_s": p.params["time_s"],
                                "force_N": p.params["force"], "recovered": r["recovered"],
                                "attribution": r["attribution"]})

    say("reproduce: single walks (Figs. 3, 5, 6, 8)")
    walks: Dict[str, Any] = {}
    for name, ov in {**runs.fig3_runs(), **runs.fig5_runs(), "fig6": runs.fig6_run(),
                     "fig8": runs.fig8_run(fig8_profile_path())}.items():
        walks[name] = simulate(None, ov)
    checks = [{"check": name, **_walk_record(name, simulate(None, ov))} for name, ov in runs.paper_force_checks()]

    failed = sorted(set(sweep.failed) | set(sweep2.failed))
    results: Dict[str, Any] = {
        "dcmpc_version": __version__,
        "out_dir": out_dir,
        "quick": quick,
        "plan": {"times_s": list(plan.times), "controllers": list(plan.map_controllers),
                 "resolution_N": plan.resolution, "duration_s": plan.duration, "push_step": PUSH_STEP,
                 "attribution_fraction": plan.attribution_fraction},
        "fig4": {"controllers": ctrl_records, "ceiling": ceil_records},
        "point_foot": [dict(time_s=p.params["time_s"], **{k: sweep.result(p)[k] for k in ("max_force_N", "nominal_impulse_Ns")})
                       for p in plan.point_foot_points() if sweep.result(p) is not None],
        "attribution": attribution,
        "walks": {name: _walk_record(name, r) for name, r in walks.items()},
        "paper_force_checks": checks,
        "failed_points": failed,
        "sweep": {"points": len(sweep.order) + len(sweep2.order), "computed": sweep.computed + sweep2.computed,
                  "resumed": sweep.skipped + sweep2.skipped, "file": SWEEP_FILE},
    }
    for name in (*runs.FIG5_PRESETS, "fig3a", "fig3b", "fig6"):
        results["walks"][name]["attribution"] = attribute(walks[name])
    results["comparisons"] = comparisons(results)
    if figures:
        say("reproduce: figures")
        from .figures import make_figures
        results["figures"] = make_figures(out_dir, results, walks, quick=quick)
    results["wall_time_s"] = time.perf_counter() - t0
    if load0 is not None:
        results["machine"] = {"cpus": os.cpu_count(), "load_average_1min": [load0, os.getloadavg()[0]]}
    write_json(os.path.join(out_dir, "results.json"), results)
    with atomic_open(os.path.join(out_dir, "results.md"), "w") as f:
        f.write(markdown(results))
    say(f"reproduce: done in {results['wall_time_s']:.0f} s -> {out_dir}/results.md"
        + (f"; {len(failed)} points FAILED (rerun with --resume)" if failed else ""))
    return results
