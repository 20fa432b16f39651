"""``certified_ceiling``: the ceiling with a proven upper bound over every step timing (docs/ceiling.md, §4).

The search of :func:`dcmpc.experiments.ceiling.ceiling_max_push` over step durations is local, so its value
is only a lower value of the ceiling's problem. Here the maximum over **all** whole-tick durations in the
box [T + dT_min, T + dT_max] of every timed step is computed exactly by dynamic programming, per axis:

For fixed durations the largest force along an axis with gain g != 0 is, with s = sign(g), the touchdown
times E_s (since the push tick) of the steps p0.., the final double support from t_f to T = t_f + D_final
(docs/ceiling.md, §2, the reference-ZMP sum telescoped over the phases):

    |g| F_a = -s (xi_0 - r_p0) + sum_steps e^{-w E_s} (s (r_{s+1} - r_s) + b_s(d_s))
              + ankle(t_f, T) + hip_s(T) + region(T)

b_s: the step change's bound on the pushing side (ub_s for s > 0, -lb_s for s < 0), a function of that
step's duration d_s = E_s - E_{s-1} (the foot-speed reach); hip_s: the torso's range on that side, a
function of the walk's length. The objective is a sum of terms that each depend on two consecutive
touchdown times, so V_s(E) = max_d V_{s-1}(E - d) + e^{-w E}(s dr_s + b_s(d)) over the tick grid gives the
exact maximum max_timing F_a (every duration of every timed step, not a sample). The ceiling's force is
min over the axes with g != 0 of F_a, and also needs the other constraints (the other axes' capture
regions, F >= 0) to hold; dropping them is a relaxation, so

    upper_bound = min_a max_timing F_a      (a valid upper bound on the ceiling's problem)

and the lower value is the force of one concrete timing: the argmax of the binding axis (evaluated with
all constraints, :func:`evaluate_timing`), or the search's, whichever is larger. For the axis-aligned
pushes of the map the other axis has g = 0 and its region constraint holds at the argmax, so the two
meet (gap 0 up to rounding). ``feasible_plan_N`` is the force of the ceiling's per-tick plan at that timing
with the exact (unrelaxed) torso model (:func:`dcmpc.experiments.ceiling_plan.plan`): a plan that attains it.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import ScenarioError
from ..scenario import Source
from .ceiling import Axis, Setup, ceiling_max_push, evaluate_timing, hip_range, hip_samples, hip_tail_bound, setup
from .ceiling_plan import plan


def _step_bound(ax: Axis, pushed: bool, ticks_in: np.ndarray, dt: float, carry: bool, sign: float) -> np.ndarray:
    """The bound of the step change on the pushing side (ub for sign > 0, -lb for sign < 0) [m] for the
    steps' durations ``ticks_in`` (ticks after the push tick for the pushed step), as evaluate_timing."""
    reach = ax.foot_speed * dt * ticks_in
    if pushed:
        lb = np.maximum(-ax.du_max, ax.du_prev - reach)
        ub = np.minimum(ax.du_max, ax.du_prev + reach)
        stuck = lb > ub
        held = min(max(ax.du_prev, -ax.du_max), ax.du_max)
        lb, ub = np.where(stuck, held, lb), np.where(stuck, held, ub)
    else:
        lim = np.full(ticks_in.shape, ax.du_max) if carry else np.minimum(ax.du_max, reach)
        lb, ub = -lim, lim
    return ub if sign > 0 else -lb


def _delayed_hip(st: Setup, a: int, delay: int):
    """The hip's range from tick ``delay`` on (the torso in the unpushed walk's state there), discounted to
    the push tick: ``hip(total_ticks) -> (lo, hi)``, as :func:`dcmpc.experiments.ceiling.setup`'s ``hip``
    (same LP horizon and tail bound), cached."""
    prob = st.prob
    ax = prob.axes[a]
    shifted = dataclasses.replace(ax, q0=float(ax.walk_torso_angle[delay]), v0=float(ax.walk_torso_rate[delay]))
    scale = math.exp(-prob.omega * prob.tick * delay)
    fine = int(round(st.options["hip_fine_window"] / prob.tick))  # the fine samples from tick D on
    horizon = int(round(st.options["hip_horizon"] / prob.tick))
    cache: Dict[int, Tuple[float, float]] = {}

    def hip(total: int) -> Tuple[float, float]:
        rest = total - delay
        ticks = min(rest, horizon)
        ticks -= ticks % (5 * prob.sample_ticks)
        if ticks not in cache:
            cache[ticks] = (hip_range(shifted, prob.omega, prob.tick, hip_samples(ticks, prob.sample_ticks, fine))[:2]
                            if ticks > 0 else (0.0, 0.0))
        lo_h, hi_h = cache[ticks]
        tail = hip_tail_bound(shifted, prob.omega, prob.tick, ticks, rest) if rest > ticks else 0.0
        return scale * (lo_h - tail), scale * (hi_h + tail)

    return hip


def axis_maximum(st: Setup, a: int, delay_ticks: int = 0) -> Tuple[float, List[int]]:
    """Exact max over every whole-tick timing in the box of the force that axis ``a`` alone allows
    (its gain must be nonzero), and the phase ticks (p0..last, the pushed one from its start) attaining it.

    ``delay_ticks`` = D > 0: the reaction-delay bound (docs/ceiling.md, §8): every input of the ticks
    k < D (CMP, hence ankle and hip; the step change; no touchdown) is the unpushed walk's; the pushed step
    ends D + 1 ticks after the push tick at the earliest, its step change moves from the walk's at tick D - 1,
    and the torso starts from the walk's state at tick D. D = 0 is the clairvoyant ceiling."""
    prob = st.prob
    ax = prob.axes[a]
    delay = int(delay_ticks)
    avail = 0 if ax.walk_cmp is None else len(ax.walk_cmp)
    if delay < 0 or (delay > 0 and delay >= avail):
        raise ScenarioError("ceiling.reaction_delay", f"must be in [0, {avail - 1}] ticks: the unpushed walk's "
                            f"pushed step ends {avail} ticks after the push start")
    dt, w = prob.tick, prob.omega
    kk = np.arange(prob.push_ticks)
    push_unit = float(np.sum(np.exp(-w * dt * kk))) * (1.5 * dt * dt + dt / w) / prob.mass
    gain = push_unit * ax.direction
    if gain == 0.0:
        raise ValueError("axis_maximum needs an axis with a nonzero push component")
    sg = 1.0 if gain > 0 else -1.0
    p0, last = prob.p0, prob.last
    refs = ax.refs
    steps = last - p0
    el = prob.elapsed_ticks
    # allowed whole-phase ticks per step: the timed ones' ranges, later steps nominal
    choices = []
    for s in range(steps):
        if s < len(st.ranges):
            lo, hi = st.ranges[s]
            choices.append(np.arange(lo, hi + 1))
        else:
            choices.append(np.array([st.nominal[s]]))
    # ticks after the push tick of each step (the pushed step counts from the push tick)
    ins = [c - (el if s == 0 else 0) for s, c in enumerate(choices)]
    fixed, hip_d, ax_step = 0.0, None, ax
    if delay > 0:
        # the first input that may react is tick D's, so the pushed step ends one tick after it at the
        # earliest (as the clairvoyant's ends one tick after the push tick); the walk's inputs before it
        ins[0] = ins[0][ins[0] >= delay + 1]
        if ins[0].size == 0:  # the step-time box ends the pushed step before the delay is over
            raise ScenarioError("ceiling.reaction_delay", "leaves no allowed end of the pushed step")
        k = np.arange(delay)
        wk = np.exp(-w * dt * k) - np.exp(-w * dt * (k + 1))
        fixed = float(np.sum(wk * (ax.walk_cmp[:delay] - refs[p0])))  # what the walk's CMP absorbed
        hip_d = _delayed_hip(st, a, delay)
        ax_step = dataclasses.replace(ax, du_prev=float(ax.walk_step_change[delay - 1]))
    e_max = int(sum(int(np.max(c)) for c in ins))
    disc = np.exp(-w * dt * np.arange(e_max + 1))
    V = np.full(e_max + 1, -math.inf)
    V[0] = 0.0
    back: List[np.ndarray] = []
    for s in range(steps):
        j = p0 + s
        reach_ticks = ins[s].astype(float) - (delay if s == 0 else 0)
        bound = _step_bound(ax_step if s == 0 else ax, s == 0, reach_ticks, dt, prob.carry_step_change, sg)
        dr = sg * (refs[j + 1] - refs[j])
        new = np.full(e_max + 1, -math.inf)
        arg = np.full(e_max + 1, -1, dtype=np.int64)
        for d, b in zip(ins[s], bound):
            d = int(d)
            if d < 1 or d > e_max:
                continue
            cand = np.full(e_max + 1, -math.inf)
            cand[d:] = V[:e_max + 1 - d] + disc[d:] * (dr + b)
            better = cand > new
            new[better] = cand[better]
            arg[better] = d
        V = new
        back.append(arg)
    d_final = st.nominal[-1]
    best, best_e = -math.inf, -1
    for e in np.flatnonzero(np.isfinite(V)):
        e = int(e)
        total = e + d_final
        t_f, T = e * dt, total * dt
        ankle = (ax.zb * (math.exp(-w * dt * delay) - math.exp(-w * t_f)) +
                 ax.z_final * (math.exp(-w * t_f) - math.exp(-w * T)))
        lo_h, hi_h = st.hip(a, total) if hip_d is None else hip_d(total)
        region = (ax.z_final + prob.terminal_margin) * math.exp(-w * T)
        val = V[e] + ankle + (hi_h if sg > 0 else -lo_h) + region
        if val > best:
            best, best_e = val, e
    const = -sg * (ax.xi0 - refs[p0]) + sg * fixed
    ticks_in: List[int] = []
    e = best_e
    for s in range(steps - 1, -1, -1):
        d = int(back[s][e])
        ticks_in.append(d)
        e -= d
    ticks_in.reverse()
    phase_ticks = [ticks_in[0] + el] + ticks_in[1:] + [d_final]
    return (const + best) / abs(gain), phase_ticks


def certified_ceiling(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
                      direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None,
                      time_s: Optional[float] = None, duration: Optional[float] = None,
                      search: bool = True, feasible_plan: bool = True, **method_options: Any) -> Dict[str, Any]:
    """The ceiling with a certificate: an upper bound over every step timing and a timing attaining a lower
    value (module doc). Arguments as :func:`ceiling_max_push`; ``search``: also run its local search (the
    cross-check, and a lower value when it is better); ``feasible_plan``: also build the per-tick plan with
    the exact torso model at the best timing.

    Returns:
        JSON-ready dict: ``upper_bound_N``, ``lower_bound_N``, ``gap`` ((upper - lower)/upper),
        ``step_durations_s`` of the lower value, ``per_axis_upper_bound_N``, ``search_ceiling_N`` (the local
        search's value, None without ``search``), ``feasible_plan_N``, ``direction``, ``step``, ``time_s``,
        ``duration_s``, ``wall_time_s``, ``search_wall_time_s``.
    """
    t0 = time.perf_counter()
    kw = dict(direction=direction, step=step, time_s=time_s, duration=duration)
    st = setup(scenario, overrides, **kw, **method_options)
    prob = st.prob
    uppers: Dict[str, float] = {}
    candidates: List[List[int]] = []
    for a, name in enumerate("xy"):
        if prob.axes[a].direction != 0.0:
            f, ticks = axis_maximum(st, a)
            uppers[name] = f
            candidates.append(ticks)
    upper = min(uppers.values())
    lower, best = -math.inf, None
    for ticks in candidates:
        r = evaluate_timing(prob, ticks, st.hip)
        if r["F"] is not None and r["F"] > lower:
            lower, best = r["F"], ticks
    searched, t_search = None, 0.0
    if search:
        ts = time.perf_counter()
        c = ceiling_max_push(scenario, overrides, **kw, **method_options)
        t_search = time.perf_counter() - ts
        searched = c["max_force_N"]
        if c["optimal"].get("feasible") and searched > lower:
            lower = searched
            best = [int(round(d / prob.tick)) for d in c["optimal"]["step_durations_s"]] + [st.nominal[-1]]
    upper = max(upper, 0.0)
    lower = max(lower, 0.0)
    feasible = None
    if feasible_plan and best is not None and lower > 0.0:
        feasible = plan(st, best, lower)["max_force_N"]
    return {
        "upper_bound_N": float(upper), "lower_bound_N": float(lower),
        "gap": (upper - lower) / upper if upper > 0.0 else 0.0,
        "step_durations_s": None if best is None else [t * prob.tick for t in best[:-1]],
        "per_axis_upper_bound_N": uppers, "search_ceiling_N": searched,
        "feasible_plan_N": None if feasible is None else float(feasible),
        "direction": list(st.unit), "step": st.scenario.push["step"], "time_s": st.scenario.push["time"],
        "duration_s": st.duration, "wall_time_s": time.perf_counter() - t0, "search_wall_time_s": t_search,
        "method": "exact dynamic programme over every whole-tick step timing per axis (upper bound) + the "
                  "attaining timing evaluated with every constraint (lower value)",
    }


#: the reaction delay's range [s]: up to the pushed step's rest in the unpushed walk (checked per point)
REACTION_DELAY_MAX = 0.5


def _delay_ticks(st: Setup, reaction_delay: float) -> int:
    if not (isinstance(reaction_delay, (int, float)) and math.isfinite(reaction_delay)
            and 0.0 <= reaction_delay <= REACTION_DELAY_MAX):
        raise ScenarioError("ceiling.reaction_delay", f"must be a number of seconds in [0, {REACTION_DELAY_MAX}], "
                            f"got {reaction_delay!r}")
    return int(round(reaction_delay / st.prob.tick))


def delayed_upper_bound(st: Setup, delay_ticks: int) -> Dict[str, Any]:
    """The reaction-delay bound for a prepared problem: min over the pushing axes of
    :func:`axis_maximum` with ``delay_ticks``; returns ``upper_bound_N``, ``per_axis_upper_bound_N``,
    ``step_durations_s`` (the binding axis's argmax timing, the pushed step from its start)."""
    uppers: Dict[str, float] = {}
    timings: Dict[str, List[int]] = {}
    for a, name in enumerate("xy"):
        if st.prob.axes[a].direction != 0.0:
            uppers[name], timings[name] = axis_maximum(st, a, delay_ticks)
    binding = min(uppers, key=uppers.get)
    return {"upper_bound_N": float(max(uppers[binding], 0.0)), "per_axis_upper_bound_N": uppers,
            "step_durations_s": [t * st.prob.tick for t in timings[binding][:-1]]}


def causal_ceiling(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
                   direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None,
                   time_s: Optional[float] = None, duration: Optional[float] = None,
                   reaction_delay: float = 0.0, force: Optional[float] = None, push_future: bool = False,
                   **method_options: Any) -> Dict[str, Any]:
    """The reaction-delay (information-limited) bound of docs/ceiling.md §8 beside the clairvoyant one.

    Args:
        scenario, overrides, direction, step, time_s, duration, method_options: as :func:`certified_ceiling`.
        reaction_delay: D [s] in [0, 0.5], whole ticks (rounded): every input of the first D after the push
            start is the unpushed walk's (a controller that has not yet reacted to the push). D = 0 is the
            clairvoyant ceiling; in our loop the push's first increment is measured on its own tick, so
            D = 0 is also the only delay that bounds every causal controller there (§8).
        force: optional [N] >= 0, e.g. a controller's max push + the grid: also return
            ``equivalent_delay_s``, the largest whole-tick delay whose bound is still >= ``force`` (bisection;
            the bound does not increase with the delay), i.e. the controller recovers no more than an ideal
            controller reacting that late could.
        push_future: also bound what knowing the push's duration in advance is worth (the push measured at
            once, D = 0): ``nonanticipative`` = :func:`push_future_interval` (about 15 s more per point).

    Returns:
        JSON-ready dict: ``upper_bound_N`` (the delayed bound), ``clairvoyant_upper_bound_N`` (D = 0),
        ``per_axis_upper_bound_N``, ``step_durations_s``, ``reaction_delay_s``, ``delay_ticks``,
        ``equivalent_delay_s`` (None without ``force``), ``nonanticipative`` (None without ``push_future``),
        ``direction``, ``step``, ``time_s``, ``duration_s``, ``wall_time_s``.

    Raises:
        ScenarioError: as :func:`certified_ceiling`; ``ceiling.reaction_delay`` outside [0, 0.5] s or not
            below the unpushed walk's rest of the pushed step; ``ceiling.force`` negative or not finite.
    """
    t0 = time.perf_counter()
    st = setup(scenario, overrides, direction=direction, step=step, time_s=time_s, duration=duration,
               **method_options)
    d = _delay_ticks(st, reaction_delay)
    if force is not None and not (isinstance(force, (int, float)) and math.isfinite(force) and force >= 0.0):
        raise ScenarioError("ceiling.force", f"must be a finite force >= 0 N, got {force!r}")
    clair = delayed_upper_bound(st, 0)
    out = delayed_upper_bound(st, d) if d > 0 else clair
    equivalent = None
    if force is not None:
        avail = len(st.prob.axes[0].walk_cmp) - 1
        bounds: Dict[int, float] = {0: clair["upper_bound_N"]}

        def bound(k: int) -> float:
            if k not in bounds:
                bounds[k] = delayed_upper_bound(st, k)["upper_bound_N"]
            return bounds[k]

        if bound(0) < force:
            equivalent = None  # above even the clairvoyant bound
        elif bound(avail) >= force:
            equivalent = avail * st.prob.tick
        else:
            lo, hi = 0, avail  # bound(lo) >= force > bound(hi)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if bound(mid) >= force:
                    lo = mid
                else:
                    hi = mid
            equivalent = lo * st.prob.tick
    na = None
    if push_future:
        flipped = setup(scenario, overrides, direction=(-st.unit[0], -st.unit[1]), step=step, time_s=time_s,
                        duration=duration, **method_options)
        na = push_future_interval(st, flipped)
    return {
        "nonanticipative": na,
        "upper_bound_N": out["upper_bound_N"], "clairvoyant_upper_bound_N": clair["upper_bound_N"],
        "per_axis_upper_bound_N": out["per_axis_upper_bound_N"], "step_durations_s": out["step_durations_s"],
        "reaction_delay_s": d * st.prob.tick, "delay_ticks": d, "force_N": force,
        "equivalent_delay_s": equivalent,
        "direction": list(st.unit), "step": st.scenario.push["step"], "time_s": st.scenario.push["time"],
        "duration_s": st.duration, "wall_time_s": time.perf_counter() - t0,
        "method": "the certified ceiling's dynamic programme with the first reaction_delay of inputs fixed to the "
                  "unpushed walk's (upper bound)",
    }


def truncation_slack(st: Setup, phase_ticks: Sequence[int]) -> Optional[Dict[str, Any]]:
    """Whether one causal policy recovers the push at the timing's largest force (:func:`evaluate_timing`)
    **and every truncation of it** (the same force,
    stopping after tau = 1 .. push_ticks - 1 ticks, unknown in advance) for the timing ``phase_ticks``
    (docs/ceiling.md §8, "The push's future"). The policy: the clairvoyant plan's inputs at that force (every
    input at its pushing-side limit, the pushed step's change moving at full foot speed towards its landing
    value) until the push stops; then the same timing and hip motion, and the ankle and the step changes not
    yet landed re-chosen within their ranges. Per pushing axis and tau, the slack [m, discounted to the push
    tick] = (what those inputs can still take back) - (what the missing push ticks would have put in); all
    slacks >= 0 means the policy recovers every truncation. The other axes' inputs do not depend on the push.

    Returns None with ``simulation.carry_step_change_over_touchdown`` (not modelled), else
    ``{"min_slack_m", "worst_tau_ticks", "per_axis": {name: min slack}, "force_N"}``; raises ValueError
    if the timing recovers no push."""
    prob = st.prob
    if prob.carry_step_change:
        return None
    r = evaluate_timing(prob, phase_ticks, st.hip)
    if r["F"] is None:
        raise ValueError("the timing recovers no push")
    force = float(r["F"])
    dt, w = prob.tick, prob.omega
    p0, last = prob.p0, prob.last
    ticks_in = [n - (prob.elapsed_ticks if j == p0 else 0) for j, n in zip(range(p0, last + 1), phase_ticks)]
    ends = np.cumsum(ticks_in)            # touchdown ticks (since the push tick) of steps p0..last-1, then T
    starts = ends - np.array(ticks_in)
    t_f, total = int(starts[-1]), int(ends[-1])
    unit = (1.5 * dt * dt + dt / w) / prob.mass
    disc = np.exp(-w * dt * np.arange(prob.push_ticks + 1))
    per_axis: Dict[str, float] = {}
    worst, worst_tau = math.inf, None
    for a, (name, ax) in enumerate(zip("xy", prob.axes)):
        if ax.direction == 0.0:
            continue
        sg = 1.0 if ax.direction > 0 else -1.0
        du_range = r["per_axis"][a]["du_range"]
        best_a = math.inf
        for tau in range(1, prob.push_ticks):
            missing = abs(ax.direction) * unit * force * float(np.sum(disc[tau:prob.push_ticks]))
            t0 = min(tau, t_f)
            back = 2.0 * ax.zb * (math.exp(-w * dt * t0) - math.exp(-w * dt * t_f))  # ankle, single support
            back += 2.0 * ax.z_final * (math.exp(-w * dt * max(tau, t_f)) - math.exp(-w * dt * total))
            back += 2.0 * (ax.z_final + prob.terminal_margin) * math.exp(-w * dt * total)  # the end region
            for s in range(last - p0):
                e, b = int(ends[s]), int(starts[s])
                if e <= tau:
                    continue  # landed: its change is spent
                lb, ub = du_range[s]
                land = ub if sg > 0 else lb  # the plan's landing value (its pushing-side limit)
                # where the plan's foot is at tau: moving at full speed from the step's start value
                start = (ax.du_prev if s == 0 else 0.0)
                moved = ax.foot_speed * dt * max(0, tau - b)
                now = min(land, start + moved) if sg > 0 else max(land, start - moved)
                reach = ax.foot_speed * dt * (e - max(tau, b))
                box = ax.du_max if s == 0 else min(ax.du_max, ax.foot_speed * dt * (e - b))
                other = max(-box, now - reach) if sg > 0 else min(box, now + reach)
                back += abs(land - other) * math.exp(-w * dt * e)
            slack = back - missing
            if slack < best_a:
                best_a = slack
            if slack < worst:
                worst, worst_tau = slack, tau
        per_axis[name] = float(best_a)
    return {"min_slack_m": float(worst), "worst_tau_ticks": worst_tau, "per_axis": per_axis, "force_N": force}


def _forced_end(st: Setup, end_ticks: int, push_ticks: Optional[int] = None) -> Setup:
    """A copy of ``st`` whose pushed step ends exactly ``end_ticks`` after the push tick (and, with
    ``push_ticks``, whose push lasts that many ticks)."""
    prob = st.prob if push_ticks is None else dataclasses.replace(st.prob, push_ticks=int(push_ticks))
    ranges = list(st.ranges)
    e = st.prob.elapsed_ticks + int(end_ticks)
    ranges[0] = (e, e)
    return dataclasses.replace(st, prob=prob, ranges=ranges)


def nonanticipative_bound(st: Setup, flipped: Setup, a: int) -> Dict[str, Any]:
    """Upper bound on the ceiling of controllers that know the push only as it has acted (docs/ceiling.md
    §8, "The push's future"), along axis ``a`` (its gain nonzero), for the family of pushes of force F that
    stop after an unknown number tau of ticks (1 .. push_ticks). ``flipped``: the same problem set up for the
    opposite push direction.

    A controller that ends the pushed step at tick e < push_ticks decided so at tick e - 1, having seen the
    push's first e ticks, so it has ended it at e also in the push that stops after e ticks. For the bound,
    only that touchdown is shared and only those two pushes are asked for (a relaxation): with B_e the
    ceiling with the pushed step ending at e (the full push) and F_min,e the least force at which the
    e-tick push is recoverable with the step ending at e (the opposite direction's maximum, negated),
    NA = max(max over e < push_ticks with B_e >= F_min,e of B_e, max over e >= push_ticks of B_e).
    Each B_e and F_min,e is the dynamic programme of :func:`axis_maximum` with the end forced."""
    prob = st.prob
    lo, hi = st.ranges[0]
    el, n = prob.elapsed_ticks, prob.push_ticks
    per_end = []
    best, best_e = -math.inf, None
    for e in range(max(1, lo - el), min(hi - el, n - 1) + 1):
        b_e = axis_maximum(_forced_end(st, e), a)[0]
        f_flip = axis_maximum(_forced_end(flipped, e, push_ticks=e), a)[0]
        # the e-tick push of force F is recoverable only if F >= -f_flip (its lower side, the timing free)
        # (the e-tick push's gain equals the flipped problem's: both use push_ticks = e)
        f_min = max(0.0, -f_flip)
        ok = b_e >= f_min
        per_end.append({"end_ticks": e, "full_push_bound_N": float(b_e), "truncated_min_force_N": float(f_min),
                        "allowed": bool(ok)})
        if ok and b_e > best:
            best, best_e = b_e, e
    late = None
    if hi - el >= n:  # ending at or after the push's last tick: nothing is committed before the push is known
        st_late = dataclasses.replace(st, ranges=[(max(lo, el + n), hi)] + list(st.ranges[1:]))
        late = axis_maximum(st_late, a)[0]
        if late > best:
            best, best_e = late, None
    return {"upper_bound_N": float(max(best, 0.0)), "end_ticks": best_e,
            "late_end_bound_N": None if late is None else float(late),
            "per_end": per_end}


def push_future_interval(st: Setup, flipped: Setup) -> Dict[str, Any]:
    """Where the ceiling of controllers that measure the push at once but do not know how long it lasts lies
    (docs/ceiling.md §8): ``upper_bound_N`` = min over the pushing axes of :func:`nonanticipative_bound`
    (a relaxation: only the touchdown shared, only the full and the e-tick push asked for); ``lower_value_N``
    = the ceiling B_e with the pushed step ending at e, for the first e from the clairvoyant optimum's on
    whose plan passes :func:`truncation_slack` (one causal policy that recovers the push and every
    truncation; at most 50 ends tried), None if none does; ``lower_end_ticks`` that e."""
    prob = st.prob
    uppers, lower, lower_e = [], None, None
    for a in range(2):
        if prob.axes[a].direction != 0.0:
            uppers.append(nonanticipative_bound(st, flipped, a)["upper_bound_N"])
    best = delayed_upper_bound(st, 0)
    lo, hi = st.ranges[0]
    e0 = int(round(best["step_durations_s"][0] / prob.tick)) - prob.elapsed_ticks
    for e in range(e0, min(hi - prob.elapsed_ticks, e0 + 50) + 1):
        forced = _forced_end(st, e)
        cands = [axis_maximum(forced, a)[1] for a in range(2) if prob.axes[a].direction != 0.0]
        vals = [(evaluate_timing(prob, c, st.hip)["F"], c) for c in cands]
        vals = [(f, c) for f, c in vals if f is not None]
        if not vals:
            continue
        f, ticks = max(vals, key=lambda v: v[0])
        chk = truncation_slack(st, ticks)
        if chk is not None and chk["min_slack_m"] >= 0.0:
            lower, lower_e = float(f), e
            break
    return {"upper_bound_N": float(min(uppers)), "lower_value_N": lower, "lower_end_ticks": lower_e,
            "clairvoyant_N": best["upper_bound_N"]}
