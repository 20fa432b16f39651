"""The Python problem API, ``dcmpc.NMPC(...).solve(dict)`` (dcmpc.controllers.nmpc.problem): required keys are
required, types and shapes are checked, every failure is a ScenarioError naming the key; numbers of
the right type outside the contract's ranges give ``status == "invalid_input"``."""
import math

import numpy as np
import pytest

from dcmpc import NMPC, ScenarioError, record_problems
from dcmpc.controllers.nmpc.problem import HORIZON_DOUBLE_SUPPORT, HORIZON_KEYS, INPUT_KEYS, core_problem


@pytest.fixture(scope="module")
def problem():
    rec = record_problems({"controller": {"type": "nmpc"}, "push": {"force": [300.0, 0.0], "step": 2}}, every=500)
    return rec.problems[len(rec.problems) // 2]


@pytest.fixture(scope="module")
def mpc():
    return NMPC()


def error(mpc, problem, **changes):
    bad = dict(problem)
    for k, v in changes.items():
        if v is KeyError:
            bad.pop(k)
        else:
            bad[k] = v
    with pytest.raises(ScenarioError) as info:
        mpc.solve(bad)
    assert "\n" not in str(info.value)
    return info.value


def test_an_empty_problem_is_refused_not_solved(mpc):
    exc = error(mpc, {})
    assert exc.key == "problem.time" and "required key missing" in str(exc)


@pytest.mark.parametrize("key", sorted(INPUT_KEYS) + list(HORIZON_KEYS))
def test_every_key_is_required(mpc, problem, key):
    exc = error(mpc, problem, **{key: KeyError})
    assert exc.key == f"problem.{key}" and "required key missing" in str(exc)


def test_the_horizon_keys_go_together_when_they_are_optional(problem):
    without = {k: v for k, v in problem.items() if k not in HORIZON_KEYS and k != HORIZON_DOUBLE_SUPPORT}
    assert "horizon_dcm" not in core_problem(without, need_horizon=False)
    partial = dict(without, horizon_dcm=problem["horizon_dcm"])
    with pytest.raises(ScenarioError, match="problem.horizon_stage_time: required key missing"):
        core_problem(partial, need_horizon=False)


@pytest.mark.parametrize("key, value, expected", [
    ("time", "1.5", "must be a number, got string '1.5'"),
    ("time", 1 + 2j, "must be a number, got complex"),
    ("time", None, "must be a number, got NoneType"),
    ("time", [1.0], "must be a number, got array"),
    ("time", True, "must be a number, got boolean"),
    ("phase", 2.9, "must be an integer, got float 2.9"),
    ("phase", math.nan, "must be an integer, got float nan"),
    ("phase", np.float64(3.0), "must be an integer, got float 3.0"),
    ("phase", 10**12, "must be an integer in [-2^31, 2^31 - 1]"),
    ("double_support", "false", "must be true or false, got string 'false'"),
    ("double_support", 0, "must be true or false, got integer 0"),
    ("dcm_error", [0.1, "x"], "must be an array of 2 numbers"),
    ("dcm_error", [0.1, None], "must be an array of 2 numbers"),
    ("dcm_error", [1j, 0.0], "must be an array of 2 numbers"),
    ("dcm_error", [True, False], "must be an array of 2 numbers"),
    ("dcm_error", np.zeros(3), "got an array of shape (3,)"),
    ("dcm_error", np.array(["a", "b"]), "must be an array of 2 numbers"),
    ("dcm_error", 0.0, "must be an array of 2 numbers"),
    ("dcm_error", {"x": 0}, "must be an array of 2 numbers"),
    ("horizon_dcm", np.zeros((15, 3)), "got an array of shape (15, 3)"),
    ("horizon_dcm", np.zeros((0, 2)), "must have 1 to 64 rows, got 0"),
    ("horizon_phase", np.zeros(15), "must be an array of integers"),
    ("horizon_phase", np.zeros(14, dtype=np.int32), "as many rows as problem.horizon_dcm (15), got 14"),
    ("horizon_step_duration", [[0.7]] * 15, "got an array of shape (15, 1)"),
])
def test_wrong_types_and_shapes_name_the_key(mpc, problem, key, value, expected):
    exc = error(mpc, problem, **{key: value})
    assert exc.key == f"problem.{key}", str(exc)
    assert expected in str(exc), str(exc)


def test_unknown_keys_get_a_suggestion(mpc, problem):
    exc = error(mpc, problem, dcm_eror=[0.0, 0.0])
    assert exc.key == "problem.dcm_eror" and "did you mean 'dcm_error'?" in str(exc)
    assert isinstance(exc, ValueError)  # ScenarioError is a ValueError (the documented contract)


@pytest.mark.parametrize("key, value", [
    ("dcm_error", [math.nan, 0.0]), ("time", math.inf), ("dcm", [10**400, 0.0]), ("time_in_phase", -1.0),
    ("control_period", 0.0), ("phase", -3), ("horizon_step_duration", np.full(15, -1.0)),
])
def test_numbers_outside_the_contract_are_invalid_input_not_errors(mpc, problem, key, value):
    bad = dict(problem, **{key: np.asarray(value) if isinstance(value, list) and key != "dcm" else value})
    sol = mpc.solve(bad)
    assert sol.status == "invalid_input"
    assert np.all(np.isfinite(sol.zmp_offset)) and math.isfinite(sol.step_time_change)
    assert mpc.solve(problem).status in ("ok", "iteration_cap")


def test_lists_numpy_scalars_and_ints_for_floats_are_accepted(mpc, problem):
    listed = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in problem.items()}
    listed["time"] = int(round(listed["time"]))  # an integer where a float is expected is fine
    listed["phase"] = np.int64(listed["phase"])
    listed["double_support"] = np.bool_(listed["double_support"])
    mpc.reset()
    a = mpc.solve(listed)
    assert a.status in ("ok", "iteration_cap")


def test_a_key_with_a_newline_still_gives_one_line(mpc, problem):
    # found by fuzz/fuzz_problem.py: "problem.zmp_offset_min\n~: unknown key ..." was two lines
    exc = error(mpc, problem, **{"zmp_offset_min\n~": 0.0})
    assert "\n" not in str(exc) and "did you mean 'zmp_offset_min'?" in str(exc)
    exc = error(mpc, problem, **{"x" * 10**6: 0.0})  # the key is shortened (the valid keys are listed after it)
    assert exc.key.endswith(" characters)") and len(exc.key) < 250 and len(str(exc)) < 1000


def test_validate_explains_what_compute_would_refuse(mpc, problem):
    assert mpc.validate(problem) == ""
    assert mpc.solve(problem).input_error == ""
    bad = dict(problem, horizon_stage_time=0.02)
    message = "horizon.stage_time: must equal NmpcParameters::stage_time = 0.025 s, got 0.02"
    assert mpc.validate(bad) == message
    solution = mpc.solve(bad)
    assert solution.status == "invalid_input" and solution.input_error == message
    short = dict(problem, **{k: np.asarray(problem[k])[:5] for k in (*HORIZON_KEYS, HORIZON_DOUBLE_SUPPORT)
                             if k != "horizon_stage_time"})
    assert mpc.validate(short) == f"horizon.length: must be in [{mpc.horizon}, 64], got 5"
    spoilt = dict(problem, dcm_error=[float("nan"), 0.0])
    assert mpc.validate(spoilt) == "dcm_error.x: must be in [-100, 100] m, got nan"


def test_every_controller_binds_validate_input(problem):
    from dcmpc import _core
    ankle = _core.AnkleController(_core.AnkleParameters())
    assert ankle.validate_input(core_problem(problem)) == ""
    # the ankle controller needs no horizon, so its sampling is not its business
    assert ankle.validate_input(core_problem(dict(problem, horizon_stage_time=0.02))) == ""
    assert "time_in_phase: must be in [0, 20] s, got -1" == ankle.validate_input(
        core_problem(dict(problem, time_in_phase=-1.0)))


def test_a_problem_nested_too_deep_is_refused_with_the_problem_limit(mpc, problem):
    exc = error(mpc, problem, dcm_error=[[[[[0.0]]]]])
    assert exc.key == "problem" and "nested more than 3" in str(exc)
    assert "a problem is a dict of numbers, vectors and (n, 2) arrays" in str(exc) and "scenario" not in str(exc)


def test_horizon_double_support_is_optional_and_checked(problem):
    assert HORIZON_DOUBLE_SUPPORT in problem and not problem[HORIZON_DOUBLE_SUPPORT].any()  # the straight walk
    without = {k: v for k, v in problem.items() if k != HORIZON_DOUBLE_SUPPORT}
    assert HORIZON_DOUBLE_SUPPORT not in core_problem(without)
    n = len(problem["horizon_dcm"])
    with pytest.raises(ScenarioError, match="problem.horizon_double_support: must have as many rows"):
        core_problem(dict(problem, horizon_double_support=[False] * (n + 1)))
    with pytest.raises(ScenarioError, match="problem.horizon_double_support: must be a 1-D array of true/false"):
        core_problem(dict(problem, horizon_double_support=[0] * n))
