"""``max_push``: the largest push force that is still recovered (the paper's Fig. 4 quantity;
"recovered" as :mod:`dcmpc.verdict` defines it: the whole push applied, no fall, at rest at the end).

The push is rectangular, ``F d`` for ``duration`` seconds (d: the unit ``direction``), starting at
``time`` s into step ``step``. Forces are searched on the grid of multiples of ``resolution`` (N):

1. bracket: walk at ``start``, 2 ``start``, 4 ``start``, ... (the last one capped at ``cap``)
   until one falls; if ``start`` already falls the bracket is [0, start]; if ``cap`` is
   recovered the search stops there (``capped``: the true maximum is higher);
2. integer bisection between the largest recovered and the smallest failing grid point, so the
   result is the largest recovered grid force and ``first_failing_force_N`` = max + resolution;
3. when the maximum is 0 N, the unpushed walk is also run (it must recover).

The search **assumes monotonicity** (every force below a recovered one is recovered, every force
above a failing one fails); it is not guaranteed in closed loop (e.g. a larger push can trigger an
earlier, more favourable step). A cheap check: max + resolution fails by construction, and one
more walk at max + 2 resolution must fail too (``monotone_check``). Typical cost: about 10 walks
(a failing walk stops at the fall, so it is shorter); ``jobs`` > 1 runs that many walks per round
in threads (fewer rounds, somewhat more walks).

``nominal_impulse_Ns`` = ``max_force_N`` x ``duration`` (the paper's convention: 470 N x 0.05 s = 23.5 N s);
``applied_impulse_Ns`` is what the loop applied at that force (the push lasts 51 ticks for 0.05 s).
"""
from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from ..errors import ScenarioError
from ..fields import Float, Vec2, fmt_number, show, unit_vector
from ..scenario import Source, load_scenario
from ..schema import PUSH_FORCE_MAX
from ..simulation import simulate

RESOLUTION = Float(10.0, "force grid step", "N", lo=0.01, hi=1000.0)
START = Float(80.0, "first force of the bracket search", "N", lo=0.0, hi=PUSH_FORCE_MAX, lo_open=True)
CAP = Float(5000.0, "largest force tried", "N", lo=0.0, hi=PUSH_FORCE_MAX, lo_open=True)
DURATION = Float(0.05, "push duration", "s", lo=0.0, hi=10.0, lo_open=True)
DIRECTION = Vec2((1.0, 0.0), "push direction (normalised)", "", names=("dx", "dy"))


@dataclass
class GridSearch:
    """Outcome of :func:`search_grid`, in grid units (force = units x resolution).

    Attributes:
        largest_recovered: the largest recovered grid point (0 when even the first one failed;
            0 itself is not evaluated by the search).
        first_failing: the smallest failing grid point (None when capped).
        capped: the cap itself was recovered.
        trace: (units, recovered) in evaluation order.
    """

    largest_recovered: int
    first_failing: Optional[int]
    capped: bool
    trace: List[Tuple[int, bool]] = field(default_factory=list)


def search_grid(recovers: Callable[[int], bool], start: int, cap: int, width: int = 1,
                evaluate: Optional[Callable[[List[int]], List[bool]]] = None) -> GridSearch:
    """Doubling bracket from ``start`` (capped at ``cap``), then integer bisection (see module doc).

    ``recovers(k)`` is called at most once per k; assumes it is monotone (True below, False above).
    ``width`` > 1 evaluates that many points per round (``evaluate(points) -> results``, e.g. in
    parallel): the next doublings at once, then ``width`` evenly spaced points of the bracket.
    """
    if not 1 <= start <= cap:
        raise ValueError(f"need 1 <= start <= cap, got start {start}, cap {cap}")
    if width < 1:
        raise ValueError(f"need width >= 1, got {width}")
    trace: List[Tuple[int, bool]] = []
    run = evaluate or (lambda points: [recovers(k) for k in points])

    def batch(points: List[int]) -> Tuple[Optional[int], Optional[int]]:
        """(largest recovered below the smallest failing, smallest failing) among ``points``."""
        results = [bool(r) for r in run(points)]
        trace.extend(zip(points, results))
        failing = [k for k, ok in zip(points, results) if not ok]
        first_fail = min(failing) if failing else None
        good = [k for k, ok in zip(points, results) if ok and (first_fail is None or k < first_fail)]
        return (max(good) if good else None), first_fail

    lo, k = 0, start
    while True:
        points = sorted({min(k * 2 ** j, cap) for j in range(width)})
        good, fail = batch(points)
        lo = good if good is not None else lo
        if fail is not None:
            hi = fail
            break
        if points[-1] >= cap:
            return GridSearch(lo, None, True, trace)
        k = min(2 * points[-1], cap)
    while hi - lo > 1:
        points = sorted({lo + max(1, round(j * (hi - lo) / (width + 1))) for j in range(1, width + 1)} - {hi})
        good, fail = batch([p for p in points if lo < p < hi])
        lo = good if good is not None else lo
        hi = fail if fail is not None else hi
    return GridSearch(lo, hi, False, trace)


def unit_direction(direction: Sequence[float], key: str = "max_push.direction") -> Tuple[float, float]:
    """The normalised direction (scaled before the norm: no overflow or underflow); a zero (or
    non-finite) vector raises ScenarioError naming ``key``."""
    return unit_vector(DIRECTION.parse(direction, key), key)


def max_push(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
             controller: Optional[str] = None, direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None,
             time_s: Optional[float] = None, duration: Optional[float] = None, preset: Optional[str] = None,
             variant: Optional[str] = None, disable: Optional[Sequence[str]] = None,
             qp_backend: Optional[str] = None, resolution: float = 10.0, start: float = 80.0, cap: float = 5000.0,
             check_monotone: bool = True, jobs: int = 1,
             progress: Optional[Callable[[str], None]] = None,
             simulate_fn: Optional[Callable[[Any], Any]] = None) -> Dict[str, Any]:
    """Largest recovered push force along ``direction`` (see the module docstring for the search).

    Args:
        scenario, overrides: the walk, as for :func:`dcmpc.simulate` (its push force is replaced).
        controller, preset, variant, disable, qp_backend: shortcuts for ``controller.*`` overrides.
        direction: push direction [dx, dy] (normalised; zero is an error).
        step, time_s: push start (step index, s since that step began); default: the scenario's.
        duration: push duration [s]; default: the scenario's rectangular push's, else 0.05 s.
        resolution: force grid step [N], in (0, 1000]; start, cap: bracket start and cap [N].
        check_monotone: also walk at max + 2 resolution (one walk).
        jobs: walks run at the same time (threads; the C++ walk releases the GIL). With jobs > 1
            each round evaluates ``jobs`` grid points: fewer rounds (less wall time), more walks.
        progress: called with one line per evaluation (e.g. ``print`` to stderr).
        simulate_fn: ``scenario -> Result`` used for every walk (default :func:`dcmpc.simulate`;
            the full-body search passes its MuJoCo walk).

    Returns:
        JSON-ready dict: ``max_force_N``, ``nominal_impulse_Ns``, ``applied_impulse_Ns``,
        ``first_failing_force_N``, ``capped``, ``controller``, ``preset``, ``variant``,
        ``disabled``, ``resolution_N``, ``direction``, ``step``, ``time_s``, ``duration_s``,
        ``evaluations``, ``wall_time_s``, ``monotone_check``, ``trace`` ([force N, recovered] in
        evaluation order), ``scenario_file``.

    Raises:
        ScenarioError: invalid scenario or search settings (one line, naming the key).
    """
    t0 = time.perf_counter()
    unit = unit_direction(direction)
    res = RESOLUTION.parse(resolution, "max_push.resolution")
    start = START.parse(start, "max_push.start")
    cap = CAP.parse(cap, "max_push.cap")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= 64:
        raise ScenarioError("max_push.jobs", f"must be an integer in [1, 64], got {show(jobs)}")
    start_units = max(1, math.ceil(start / res - 1e-9))
    cap_units = math.floor(cap / res + 1e-9)
    if cap_units < start_units:
        raise ScenarioError("max_push.cap", f"must be at least max_push.start rounded up to the resolution "
                            f"({fmt_number(start_units * res)} N), got {fmt_number(cap)}")

    ov: Dict[str, Any] = dict(overrides or {})
    for key, value in (("controller.type", controller), ("controller.preset", preset),
                       ("controller.variant", variant), ("controller.disable", disable),
                       ("controller.qp_backend", qp_backend), ("push.step", step), ("push.time", time_s)):
        if value is not None:
            ov[key] = list(value) if key == "controller.disable" else value
    if duration is None:
        duration = ov.get("push.duration")
    if duration is not None:  # explicit: must be positive
        ov["push.duration"] = duration = DURATION.parse(duration, "push.duration")
    base = load_scenario(scenario, ov)
    if duration is None:  # the scenario's rectangular push, else the default
        duration = base.push.get("duration") or DURATION.default
    base = base.replace({"push.duration": duration, "push.force": [unit[0] * res, unit[1] * res]})

    walks: Dict[int, Dict[str, Any]] = {}
    lock = threading.Lock()

    def walk(k: int) -> bool:
        with lock:
            if k in walks:
                return walks[k]["recovered"]
        force = k * res
        t = time.perf_counter()
        result = (simulate_fn or simulate)(base.replace({"push.force": [force * unit[0], force * unit[1]]}))
        ix, iy = result.core_summary["applied_impulse_Ns"]
        with lock:
            walks[k] = {"recovered": result.recovered, "applied_impulse_Ns": math.hypot(ix, iy),
                        "outcome": result.outcome()}
            if progress:
                progress(f"max-push: walk {len(walks)}: {fmt_number(force)} N -> {result.outcome()} "
                         f"({time.perf_counter() - t:.1f} s)")
        return result.recovered

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        search = search_grid(walk, start_units, cap_units, width=jobs,
                             evaluate=lambda points: list(pool.map(walk, points)))
    if search.largest_recovered == 0 and not walk(0):
        raise ScenarioError("scenario", f"the walk is not recovered even without a push ({walks[0]['outcome']}); "
                            "max-push needs a walk that recovers at 0 N")
    check = None
    if check_monotone and not search.capped:
        extra = search.first_failing + 1
        fails = not walk(extra)
        check = {"forces_N": [search.first_failing * res, extra * res], "fail": [True, fails], "passed": fails}

    best = search.largest_recovered
    ctrl = base.controller
    nmpc = ctrl["type"] == "nmpc"
    return {
        "max_force_N": best * res,
        "nominal_impulse_Ns": best * res * duration,
        "applied_impulse_Ns": walks[best]["applied_impulse_Ns"] if best in walks else 0.0,
        "first_failing_force_N": None if search.capped else search.first_failing * res,
        "capped": search.capped,
        "controller": ctrl["type"],
        "preset": ctrl.get("preset"),  # nmpc and baseline have presets
        "variant": ctrl["variant"] if nmpc else None,
        "disabled": list(ctrl["disable"]) if nmpc else [],
        "resolution_N": res,
        "direction": [unit[0], unit[1]],
        "step": base.push["step"],
        "time_s": base.push["time"],
        "duration_s": duration,
        "evaluations": len(walks),
        "jobs": jobs,
        "wall_time_s": time.perf_counter() - t0,
        "monotone_check": check,
        "trace": [[k * res, walks[k]["recovered"]] for k in walks],
        "scenario_file": base.source,
    }
