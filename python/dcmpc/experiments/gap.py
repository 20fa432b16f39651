"""``gap``: where a controller loses against the ceiling at one map point (``dcmpc gap``, docs/gap.md).

For one push (direction, step, time, duration) it runs

1. the ceiling (:func:`dcmpc.experiments.ceiling.ceiling_max_push`) and the controller's max push
   (:func:`dcmpc.experiments.max_push.max_push`);
2. the controller's walk at ``force`` (default: its first failing force, max + resolution: the push it
   loses and the ceiling recovers) and the ceiling's plan at the same force with the ceiling's optimal step
   durations (:func:`dcmpc.experiments.ceiling_plan.plan`: every input at the same fraction of its range);
3. for both, what each strategy absorbed, in DCM metres discounted to the push tick along the push
   direction (docs/ceiling.md, §2): with w_k = e^{-w k dt} - e^{-w (k+1) dt} from the push tick and d the
   unit direction, the walk's DCM at its end satisfies
   xi_K e^{-w T} = xi_0 + gamma F - sum_k w_k P_k, so the push is absorbed by d . sum_k w_k (P_k - P_k^0)
   (P^0: the unpushed walk's CMP), split into the ankle (ZMP - reference ZMP), the hip (CMP - ZMP), the step
   positions (sum_s e^{-w t_s} d . du_s at the touchdown times t_s) and the step timing (the rest of the
   reference-ZMP term: the same footholds held for other durations).

The series (time since the push start) go to ``series.csv``/``series.json``, the numbers to
``gap.json``, the overlay figure to ``gap.png`` (:func:`dcmpc.plots.gap.gap_figure`).
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, Mapping, Optional, Sequence

import numpy as np

from ..errors import ScenarioError
from ..fields import Float
from ..scenario import Source
from ..simulation import simulate
from . import ceiling as ceiling_mod
from .ceiling_plan import plan as ceiling_plan
from .max_push import max_push

FORCE = Float(None, "push force of the compared walk and plan", "N", lo=0.0, hi=1e5, lo_open=True)
REACTION_DELAY = Float(None, "reaction delay of the information-limited bound", "s", lo=0.0, hi=0.5)
STRATEGIES = ("ankle", "hip", "step_position", "step_timing")


def _weights(omega: float, dt: float, n: int) -> np.ndarray:
    k = np.arange(n)
    return np.exp(-omega * dt * k) - np.exp(-omega * dt * (k + 1))


def _absorbed(omega: float, dt: float, d: np.ndarray, zmp_ref: np.ndarray, zmp: np.ndarray, cmp: np.ndarray,
              touchdowns: Sequence[float], changes: np.ndarray, edges: Sequence[float]) -> Dict[str, np.ndarray]:
    """Discounted DCM metres along ``d`` per strategy (before subtracting the unpushed walk), per time window
    [edges[i], edges[i+1]) since the push tick (the last window runs to the end)."""
    w = _weights(omega, dt, len(cmp))
    k = np.arange(len(cmp))
    win = np.searchsorted(np.asarray(edges[1:], dtype=float), k * dt + 1e-12, side="right")
    n = len(edges)
    by = lambda vals: np.bincount(win, weights=w * vals, minlength=n)[:n]  # noqa: E731
    out = {"ankle": by((zmp - zmp_ref) @ d), "hip": by((cmp - zmp) @ d), "footing": by(zmp_ref @ d)}
    steps = np.zeros(n)
    for t, c in zip(touchdowns, changes):
        i = min(int(np.searchsorted(np.asarray(edges[1:], dtype=float), t + 1e-12, side="right")), n - 1)
        steps[i] += math.exp(-omega * t) * float(c @ d)
    out["step_position"] = steps
    return out


def _walk_series(result, i0: int) -> Dict[str, np.ndarray]:
    xy = lambda name: np.column_stack([result[name + "_x"][i0:], result[name + "_y"][i0:]])  # noqa: E731
    return {"zmp_ref": xy("zmp_ref"), "zmp": xy("zmp"), "cmp": xy("cmp"), "dcm": xy("dcm")}


def _walk_steps(result, i0: int, p0: int, refs: np.ndarray, dt: float):
    """Touchdown times (since the push tick), durations and step changes du_s (relative to the footholds
    planned at the push time, each step's own change) of the phases p0.. of a walk."""
    phase = result["phase"].astype(int)
    touch, durations = [], []
    for j in range(p0, int(phase.max())):
        idx = np.flatnonzero(phase == j)
        nxt = np.flatnonzero(phase == j + 1)
        if idx.size == 0 or nxt.size == 0:
            break
        touch.append((int(nxt[0]) - i0) * dt)
        durations.append(idx.size * dt)
    n = len(touch)
    moved = result.footholds[p0:p0 + n + 1] - refs[p0:p0 + n + 1]
    changes = np.diff(moved, axis=0) if n else np.zeros((0, 2))
    return touch, durations, changes, result.footholds[p0:p0 + n + 1]


def gap(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
        direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None, time_s: Optional[float] = None,
        duration: Optional[float] = None, force: Optional[float] = None, resolution: float = 10.0,
        search_max: bool = True, progress: Optional[Callable[[str], None]] = None,
        reaction_delay: Optional[float] = None, **ceiling_options: Any) -> Dict[str, Any]:
    """The controller's walk and the ceiling's plan at one map point, and what each strategy absorbed.

    Args:
        scenario, overrides: the walk and its controller, as for :func:`max_push` (``controller.preset``,
            ``controller.variant``, ... overrides; the push force is replaced).
        direction: push direction [dx, dy] (normalised); step, time_s, duration: the push (defaults: the
            scenario's, duration 0.05 s).
        force: push force [N] of the compared walk and plan, > 0; default: the controller's first failing
            force (its max push + ``resolution``).
        resolution: force grid of the max-push search [N].
        search_max: run the controller's max-push search (needs no ``force`` when True; False: only the walk
            and the plan at ``force``, no ``controller_max_force_N``/``share_of_ceiling``).
        progress: called with one line per stage.
        reaction_delay: optional D [s] in [0, 0.5]: also the reaction-delay bound of docs/ceiling.md §8
            (:func:`dcmpc.experiments.ceiling_bound.causal_ceiling`, inputs of the first D fixed to the unpushed
            walk's) in ``summary["causal_bound"]``, with the controller's share of it and its equivalent
            reaction delay (the largest delay whose bound is still >= its max push + ``resolution``).
        ceiling_options: method options of :func:`ceiling_max_push`.

    Returns:
        dict: ``summary`` (JSON-ready: forces, shares, per-strategy absorbed DCM metres of the walk and the
        plan, step durations and changes of both) and ``series`` (name -> 1-D array, time since the push
        start; the walk's rows end with the walk, the plan's with the plan).

    Raises:
        ScenarioError: invalid scenario, push, force or option (one line, naming the key).
    """
    t0 = time.perf_counter()
    say = progress or (lambda _line: None)
    if force is not None:
        force = FORCE.parse(force, "gap.force")
    if reaction_delay is not None:  # before the search: a bad delay fails at once
        reaction_delay = REACTION_DELAY.parse(reaction_delay, "ceiling.reaction_delay")
    ov: Dict[str, Any] = dict(overrides or {})
    for key, value in (("push.step", step), ("push.time", time_s), ("push.duration", duration)):
        if value is not None:
            ov[key] = value
    say("ceiling ...")
    ceil = ceiling_mod.ceiling_max_push(scenario, ov, direction=direction, **ceiling_options)
    if not ceil["optimal"].get("feasible"):
        raise ScenarioError("gap.direction", "the ceiling recovers no push at this point")
    st = ceiling_mod.setup(scenario, ov, direction=direction, **ceiling_options)
    prob, dt, omega = st.prob, st.prob.tick, st.prob.omega
    d = np.array(st.unit)
    if force is None and not search_max:
        raise ScenarioError("gap.force", "needed when the controller's max push is not searched")
    mp = {"max_force_N": None, "first_failing_force_N": None}
    if search_max:
        say(f"ceiling {ceil['max_force_N']:.1f} N; max push of the controller ...")
        mp = max_push(scenario, ov, direction=direction, duration=st.duration, resolution=resolution,
                      check_monotone=False)
    if force is None:
        force = float(mp["first_failing_force_N"] or mp["max_force_N"])
    say(f"walk and plan at {force:.0f} N ...")
    base = st.scenario
    walk = simulate(base.replace({"push.force": [force * d[0], force * d[1]]}))
    unpushed = simulate(base.replace({"push.force": [0.0, 0.0]}))
    t_push = st.info["push_tick_time_s"]
    i0 = int(np.flatnonzero(walk.t >= t_push - 1e-9)[0])
    ticks = [int(round(x / dt)) for x in ceil["optimal"]["step_durations_s"]] + [st.nominal[-1]]
    pl = ceiling_plan(st, ticks, force)

    refs = np.column_stack([ax.refs for ax in prob.axes])
    # common time windows for "when": the ceiling plan's phases (pushed step, next step, ...)
    edges = [0.0] + [float(t) for t in ceil["optimal"]["step_durations_s"]]
    edges = list(np.cumsum(edges) - prob.elapsed_ticks * dt)
    edges = [0.0] + [e for e in edges[1:] if e > 0.0]
    u0 = _walk_series(unpushed, i0)
    u_touch, _, u_change, _ = _walk_steps(unpushed, i0, prob.p0, refs, dt)
    ref0 = _absorbed(omega, dt, d, u0["zmp_ref"], u0["zmp"], u0["cmp"], u_touch, u_change, edges)

    def split(a: Dict[str, np.ndarray]) -> Dict[str, Any]:
        per = {"ankle": a["ankle"] - ref0["ankle"], "hip": a["hip"] - ref0["hip"],
               "step_position": a["step_position"] - ref0["step_position"]}
        per["step_timing"] = (a["footing"] - ref0["footing"]) - per["step_position"]
        out = {name: float(np.sum(v)) for name, v in per.items()}
        out["total"] = sum(out[name] for name in STRATEGIES)
        out["by_window"] = {name: [float(x) for x in v] for name, v in per.items()}
        return out

    def walk_absorbed(result) -> Dict[str, Any]:
        series = _walk_series(result, i0)
        touch, _, change, _ = _walk_steps(result, i0, prob.p0, refs, dt)
        return split(_absorbed(omega, dt, d, series["zmp_ref"], series["zmp"], series["cmp"], touch, change, edges))

    def plan_absorbed(p: Dict[str, Any]) -> Dict[str, Any]:
        return split(_absorbed(omega, dt, d, p["reference_zmp"], p["reference_zmp"] + p["zmp_offset"], p["cmp"],
                               p["touchdown_s"], p["step_change"], edges))

    wseries = _walk_series(walk, i0)
    w_touch, w_dur, w_change, w_feet = _walk_steps(walk, i0, prob.p0, refs, dt)
    push_unit = float(np.sum(np.exp(-omega * dt * np.arange(prob.push_ticks)))) * (1.5 * dt * dt + dt / omega) / \
        prob.mass
    absorbed = {"controller": walk_absorbed(walk), "ceiling_plan": plan_absorbed(pl)}
    if mp["max_force_N"]:  # both at their own limit: the controller at its max, the plan at the ceiling
        fm = float(mp["max_force_N"])
        absorbed["controller_at_max"] = walk_absorbed(simulate(base.replace({"push.force": [fm * d[0], fm * d[1]]})))
    absorbed["ceiling_at_max"] = plan_absorbed(ceiling_plan(st, ticks, float(ceil["max_force_N"])))
    absorbed["windows_s"] = edges
    summary = {
        "direction": [float(d[0]), float(d[1])], "step": base.push["step"], "time_s": base.push["time"],
        "duration_s": st.duration, "force_N": force,
        "controller": {"type": base.controller["type"], "preset": base.controller.get("preset"),
                       "variant": base.controller.get("variant")},
        "controller_max_force_N": mp["max_force_N"], "ceiling_max_force_N": ceil["max_force_N"],
        # the map's share (max / ceiling) and with the grid resolution added (max + resolution) / ceiling
        "share_of_ceiling": (None if mp["max_force_N"] is None else mp["max_force_N"] / ceil["max_force_N"]),
        "share_of_ceiling_with_resolution": (None if mp["max_force_N"] is None else
                                             (mp["max_force_N"] + resolution) / ceil["max_force_N"]),
        "resolution_N": resolution,
        "walk_outcome": walk.outcome(), "walk_recovered": bool(walk.recovered),
        "plan_force_N": pl["force_N"], "plan_alpha": pl["alpha"],
        "plan_final_dcm_error_m": pl["final_dcm_error_m"], "plan_final_region_m": pl["final_region_m"],
        # what the push puts in and what each strategy took out (discounted DCM metres along d)
        "push_m": push_unit * force, "push_m_per_N": push_unit,
        "absorbed_m": absorbed,
        "controller_step_durations_s": w_dur, "ceiling_step_durations_s": pl["durations_s"],
        "controller_step_changes_m": w_change.tolist(), "ceiling_step_changes_m": pl["step_change"].tolist(),
        "controller_dcm_offset_change_max_m": [float(np.max(np.abs(walk["dcm_offset_change_" + a][i0:])))
                                               for a in "xy"],
        "wall_time_s": 0.0,
    }
    n_u = len(unpushed.t) - i0
    series: Dict[str, np.ndarray] = {"controller_t_s": walk.t[i0:] - walk.t[i0], "ceiling_t_s": pl["t_s"]}
    for a, name in enumerate("xy"):
        n = min(len(walk.t) - i0, n_u)
        series[f"controller_cmp_{name}"] = wseries["cmp"][:, a]
        series[f"controller_hip_cmp_{name}"] = wseries["cmp"][:, a] - wseries["zmp"][:, a]
        series[f"controller_zmp_offset_{name}"] = wseries["zmp"][:, a] - wseries["zmp_ref"][:, a]
        series[f"controller_zmp_ref_{name}"] = wseries["zmp_ref"][:, a]
        dev = np.full(len(walk.t) - i0, np.nan)
        dev[:n] = wseries["dcm"][:n, a] - u0["dcm"][:n, a]
        series[f"controller_dcm_deviation_{name}"] = dev
        series[f"controller_dcm_offset_change_{name}"] = walk["dcm_offset_change_" + name][i0:]
        series[f"controller_step_position_change_{name}"] = walk["step_position_change_" + name][i0:]
        series[f"ceiling_cmp_{name}"] = pl["cmp"][:, a]
        series[f"ceiling_hip_cmp_{name}"] = pl["hip_cmp"][:, a]
        series[f"ceiling_zmp_offset_{name}"] = pl["zmp_offset"][:, a]
        series[f"ceiling_zmp_ref_{name}"] = pl["reference_zmp"][:, a]
        m = min(len(pl["t_s"]), n_u)
        dev = np.full(len(pl["t_s"]), np.nan)
        dev[:m] = pl["dcm"][:m, a] - u0["dcm"][:m, a]
        series[f"ceiling_dcm_deviation_{name}"] = dev
    summary["controller_touchdown_s"] = w_touch
    summary["ceiling_touchdown_s"] = pl["touchdown_s"].tolist()
    summary["controller_footholds_m"] = w_feet.tolist()
    summary["ceiling_footholds_m"] = pl["footholds"].tolist()
    summary["nominal_footholds_m"] = unpushed.nominal_footholds[prob.p0:].tolist()
    if reaction_delay is not None:
        from .ceiling_bound import causal_ceiling
        say("reaction-delay bound ...")
        reached = None if mp.get("max_force_N") is None else float(mp["max_force_N"]) + resolution
        cb = causal_ceiling(scenario, ov, direction=direction, reaction_delay=reaction_delay, force=reached,
                            **ceiling_options)
        summary["causal_bound"] = {
            "reaction_delay_s": cb["reaction_delay_s"], "upper_bound_N": cb["upper_bound_N"],
            "clairvoyant_upper_bound_N": cb["clairvoyant_upper_bound_N"],
            "step_durations_s": cb["step_durations_s"],
            "share_with_resolution": None if reached is None or cb["upper_bound_N"] <= 0.0
            else reached / cb["upper_bound_N"],
            "equivalent_reaction_delay_s": cb["equivalent_delay_s"]}
    summary["wall_time_s"] = time.perf_counter() - t0
    return {"summary": summary, "series": series}


#: the files ``dcmpc gap`` writes into its folder (a rerun removes those it did not write again)
FILES = ("gap.json", "series.json", "series.csv", "gap.png")


def write(out: Dict[str, Any], out_dir: str, figure: bool = True) -> Dict[str, str]:
    """gap.json, series.json, series.csv (two blocks: controller rows, ceiling rows) and gap.png in
    ``out_dir``, written as one set (:func:`dcmpc.outdir.write_set`: a failed write leaves the
    previous run's files; a ``figure=False`` rerun removes an old gap.png); returns name -> path."""
    import csv

    from ..atomic import write_json
    from ..outdir import check_out_dir, write_set

    out_dir = check_out_dir(out_dir)
    series = out["series"]

    def write_series_csv(path: str) -> None:
        with open(path, "w", newline="") as fh:
            wr = csv.writer(fh)
            for who in ("controller", "ceiling"):
                names = [k for k in series if k.startswith(who + "_")]
                wr.writerow(["source"] + [k[len(who) + 1:] for k in names])
                for row in zip(*(series[k] for k in names)):
                    wr.writerow([who] + [f"{v:.9g}" for v in row])

    writers = {
        "gap.json": lambda path: write_json(path, out["summary"]),
        "series.json": lambda path: write_json(path, {k: [None if not np.isfinite(v) else float(v) for v in arr]
                                                      for k, arr in series.items()}),
        "series.csv": write_series_csv,
    }
    if figure:
        from ..plots.gap import gap_figure

        writers["gap.png"] = lambda path: gap_figure(out, path)
    written = write_set(out_dir, writers, FILES)
    keys = {"gap.json": "gap", "series.json": "series_json", "series.csv": "series_csv", "gap.png": "figure"}
    return {keys[name]: path for name, path in written.items()}


__all__ = ["gap", "write", "STRATEGIES"]
