"""``record_problems(scenario)``: the controller problems of one walk, for solver comparisons.

The walk runs with the scenario's controller wrapped in ``_core.RecordingController``; every
``every``-th controller call is kept (its input as a problem dict that
:meth:`dcmpc.NMPC.solve` / ``_core.NmpcController.solve`` accept, and the command it produced).
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, NamedTuple, Optional

from . import _core
from .errors import ScenarioError
from .fields import show
from .result import Result
from .scenario import Source
from .simulation import resolve, run_walk


class Recording(NamedTuple):
    """``problems, result, outputs = record_problems(...)``.

    Attributes:
        problems: problem dicts (ControllerInput fields and ``horizon_*`` arrays, numpy values); with an
            NMPC that has ``disturbance_stages`` > 0 also ``disturbance_estimate``, the estimate that
            call's plan held (``NMPC.solve`` and ``dcmpc bench`` plan with it).
        result: the walk's :class:`~dcmpc.result.Result`.
        outputs: the command of each recorded call (dicts: zmp_offset, hip_acceleration (roll,
            pitch), step_position_change, step_time_change, dcm_offset_change, status, iterations).
    """

    problems: List[Dict[str, Any]]
    result: Result
    outputs: List[Dict[str, Any]]


def record_problems(scenario: Source = None, every: int = 10, capacity: Optional[int] = None,
                    overrides: Optional[Mapping[str, Any]] = None) -> Recording:
    """Run one walk and keep every ``every``-th controller problem.

    Args:
        scenario, overrides: as for :func:`dcmpc.simulate`.
        every: keep calls 0, every, 2 every, ... (>= 1).
        capacity: at most this many records (default: enough for the whole walk). Memory is
            reserved up front, about 3.5 kB per record.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ScenarioError("every", f"must be an integer >= 1, got {show(every)}")
    sc = resolve(scenario, overrides)
    core = sc.core_parameters()
    if capacity is None:
        sim = sc.simulation
        phases = sc.gait["number_of_steps"] + 3
        walk_time = phases * sc.gait["step_duration"]
        if core.plan is not None:  # a plan: its steps, their double supports, the initial and final phases
            plan = core.plan
            phases = 2 * len(plan.steps) + 2
            walk_time = plan.initial_double_support + plan.final_double_support + sum(
                st.duration + (0.0 if k == 0 else plan.double_support if math.isnan(st.double_support)
                               else st.double_support) for k, st in enumerate(plan.steps))
        calls = math.ceil((walk_time + phases + 1.0) / sim["control_period"]) + 2
        capacity = calls // every + 1
    if isinstance(capacity, bool) or not isinstance(capacity, int) or not 0 <= capacity <= 10**6:
        raise ScenarioError("capacity", f"must be an integer in [0, 1000000], got {show(capacity)}")
    inner = sc.build_controller(core)
    recorder = _core.RecordingController(inner, capacity, every)
    result = run_walk(sc, core, recorder)
    return Recording(list(recorder.problems()), result, list(recorder.outputs()))
