"""Property-based fuzzing (Hypothesis) of the Python problem API, ``dcmpc.NMPC(...).solve(dict)``:
problems recorded from a pushed walk, then mutated (keys dropped, added or misspelt; values swapped
for wrong types, None, strings, complex numbers, bools, floats for integers, NaN/inf/huge numbers,
arrays of the wrong shape or nesting) give either a Solution whose command is finite and within the
controller's limits, with a valid status, or a one-line ``ScenarioError`` naming a ``problem.`` key,
never another exception.

Like ``test_fuzz_parsers.py``: a few examples in the normal suite, ``DCMPC_FUZZ_SECONDS=S``
(``scripts/fuzz S``) runs the property repeatedly for about S seconds."""
import math
import os
import time

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from dcmpc import NMPC, ScenarioError, record_problems  # noqa: E402
from dcmpc.controllers.nmpc.problem import HORIZON_KEYS, INPUT_KEYS  # noqa: E402

CAMPAIGN = float(os.environ.get("DCMPC_FUZZ_SECONDS", "0"))
SETTINGS = settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
KEYS = list(INPUT_KEYS) + list(HORIZON_KEYS)
STATUSES = {"ok", "iteration_cap", "qp_failure", "invalid_input", "time_budget_exceeded"}

odd_scalars = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6), st.sampled_from(["1.5", "false", "nan", ""]),
    st.complex_numbers(max_magnitude=10), st.integers(-10**30, 10**30), st.just(10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, 1, 2.9, -1, 1e9, 1e-300, 5e-324]),
    st.builds(np.float64, st.floats(allow_nan=True)), st.builds(np.int64, st.integers(-2**40, 2**40)),
    st.builds(np.bool_, st.booleans()))
odd_values = st.one_of(
    odd_scalars, st.lists(odd_scalars, max_size=4), st.lists(st.lists(odd_scalars, max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=3), odd_scalars, max_size=2),
    st.builds(lambda n, m: np.zeros((n, m)), st.integers(0, 3), st.integers(0, 3)),
    st.builds(lambda n: np.arange(n, dtype=np.int32), st.integers(0, 70)),
    st.builds(lambda n: np.full(n, np.nan), st.integers(0, 4)))


@pytest.fixture(scope="module")
def problems():
    rec = record_problems({"controller": {"type": "nmpc"},
                           "push": {"force": [400.0, 100.0], "step": 2, "time": 0.1}}, every=700)
    return rec.problems


@st.composite
def mutated_problem(draw, problems):
    p = dict(problems[draw(st.integers(0, len(problems) - 1))])
    for _ in range(draw(st.integers(0, 3))):
        op = draw(st.integers(0, 4))
        key = draw(st.sampled_from(KEYS))
        if op == 0:
            p.pop(key, None)
        elif op == 1:
            p[key] = draw(odd_values)
        elif op == 2:  # an unknown key, also one with a newline in it (found by fuzz_problem.py)
            p[draw(st.sampled_from([key + "x", key[:-1], "horizon", "extra", key + "\n~", "\u2028" * 3]))] = 0.0
        elif op == 3 and key in p:  # the right kind, an extreme value
            try:
                v = np.asarray(p[key])
            except ValueError:  # an earlier mutation left a ragged sequence: nothing to scale
                continue
            with np.errstate(all="ignore"):
                p[key] = (v * draw(st.sampled_from([np.nan, np.inf, -1e12, 0.0, 1e300]))).astype(v.dtype) \
                    if v.dtype.kind == "f" else v
        elif op == 4 and key in p:  # wrong length
            try:
                v = np.asarray(p[key])
            except ValueError:  # ragged (an earlier mutation): already the wrong shape
                continue
            if v.ndim > 0:
                p[key] = v[: draw(st.integers(0, 1))]
    return p


def check(mpc, problem):
    try:
        sol = mpc.solve(problem)
    except ScenarioError as exc:
        message = str(exc)
        assert message.startswith("problem") and "\n" not in message, message
        return
    assert sol.status in STATUSES
    L = mpc.parameters.limits
    for v in (sol.zmp_offset, sol.hip_acceleration, sol.step_position_change, sol.dcm_offset_change):
        assert np.all(np.isfinite(v))
    assert math.isfinite(sol.step_time_change)
    assert np.all(np.abs(sol.step_position_change) <= np.asarray(L.step_position_change_max) + 1e-9)
    assert L.step_time_change_min - 1e-9 <= sol.step_time_change <= L.step_time_change_max + 1e-9
    assert np.all(np.abs(sol.hip_acceleration) <= np.asarray(L.hip_accel_max) + 1e-9)


def test_nmpc_solve_dicts_give_a_bounded_solution_or_a_scenario_error(problems):
    mpc = NMPC("flat-foot")
    count = [0]

    @SETTINGS
    @given(mutated_problem(problems))
    def prop(problem):
        count[0] += 1
        check(mpc, problem)

    start = time.monotonic()
    prop()
    while CAMPAIGN and time.monotonic() - start < CAMPAIGN:
        prop()
    if CAMPAIGN:
        print(f"\n[ fuzz ] nmpc_solve_dicts: {count[0]} examples in {time.monotonic() - start:.0f} s")
    assert count[0] > 0
    assert mpc.solve(problems[0]).status in ("ok", "iteration_cap")  # served normally afterwards
