"""One controller problem as a dict (what ``record_problems`` returns, what ``NMPC.solve`` takes):
its keys, their types and shapes, checked before the C++ core sees them.

Every key of ``ControllerInput`` is required except the optional ``OPTIONAL_KEYS``, which take the
C++ ControllerInput's default when absent: the torso's acceleration interval (``torso_accel_min/max``:
the robot's limit; the controller subtracts its return PD itself), the compatible ``hip_accel_min/max``
(the older "limits minus the loop's return PD"), both +-1e7 rad/s^2 (no limit; see
:func:`hip_command_interval`), and the loop's delta u interval ``step_position_change_min/max``
(the minimum lateral foot distance; -10 / +10 m: no limit); the horizon keys are required together
(the NMPC needs its DCM reference over the horizon). A missing or unknown key, a value of the wrong type or
shape (a string, a complex number, None, a float such as 2.9 or nan for an integer key, "false"
or 0 for a boolean) raises :class:`~dcmpc.errors.ScenarioError` naming the key
(``"problem.phase: must be an integer, got float 2.9"``). Numbers of the right type but outside
the contract's ranges (NaN, inf, a DCM 1e9 m away) are passed on: the controller answers them with
``status == "invalid_input"`` and a safe command (docs/input-contract.md §1).
"""
from __future__ import annotations

import numbers
from typing import Any, Dict, Mapping

import numpy as np

from ...errors import ScenarioError
from ...fields import got, real, unknown_key_error
from ...input_limits import check_nesting

NUMBER, INTEGER, BOOLEAN, VEC2 = "a number", "an integer", "true or false", "an array of 2 numbers"
INPUT_KEYS: Dict[str, str] = {
    "time": NUMBER, "phase": INTEGER, "phase_count": INTEGER, "double_support": BOOLEAN,
    "step_adjustable": BOOLEAN, "time_in_phase": NUMBER, "step_duration_ref": NUMBER, "dcm_error": VEC2,
    "dcm": VEC2, "dcm_ref": VEC2, "support_foot": VEC2, "next_foothold": VEC2, "zmp_offset_min": VEC2,
    "zmp_offset_max": VEC2, "torso_angle": VEC2, "torso_velocity": VEC2,
    "previous_step_position_change": VEC2, "previous_step_time_change": NUMBER, "swing_yaw": NUMBER,
    "control_period": NUMBER,
}
#: optional keys and their default (the C++ ControllerInput's): [rad/s^2] (roll, pitch), [m] (x, y)
NO_ACCEL_LIMIT = 1e7
NO_STEP_LIMIT = 10.0
OPTIONAL_KEYS: Dict[str, Any] = {"torso_accel_min": (-NO_ACCEL_LIMIT,) * 2, "torso_accel_max": (NO_ACCEL_LIMIT,) * 2,
                                 "hip_accel_min": (-NO_ACCEL_LIMIT,) * 2, "hip_accel_max": (NO_ACCEL_LIMIT,) * 2,
                                 "step_position_change_min": (-NO_STEP_LIMIT,) * 2,
                                 "step_position_change_max": (NO_STEP_LIMIT,) * 2}
#: horizon arrays (n rows, 1 <= n <= 64) and their element kind; horizon_stage_time is a number
HORIZON_ARRAYS: Dict[str, str] = {"horizon_dcm": "rows", "horizon_foothold": "rows", "horizon_phase": INTEGER,
                                  "horizon_time_in_phase": NUMBER, "horizon_step_duration": NUMBER}
HORIZON_KEYS = ("horizon_stage_time", *HORIZON_ARRAYS)
#: optional (default all false): the stage's phase is an intermediate double support (C++ HorizonReference)
HORIZON_DOUBLE_SUPPORT = "horizon_double_support"
#: optional phase table (the phases from the first stage's on, at most 8 rows; the NMPC's multi-step lookahead,
#: ``lookahead_steps``, plans no later step without it): footholds [m, world] and nominal durations [s] together,
#: the intermediate-double-support flags optional (default all false)
PHASE_TABLE = ("horizon_phase_foothold", "horizon_phase_duration")
PHASE_TABLE_DOUBLE_SUPPORT = "horizon_phase_double_support"
#: optional, not a ControllerInput field: the recording NMPC's disturbance estimate at that call (CMP shift [m],
#: x, y; ``record_problems`` adds it when the controller has ``disturbance_stages`` > 0). ``NMPC.solve`` and
#: the bench's replay plan with it (NmpcController::set_disturbance_estimate) instead of the estimator's own
#: value, which needs the call one control period before.
DISTURBANCE_ESTIMATE = "disturbance_estimate"
MAX_PHASE_TABLE = 8
MAX_ROWS = 64
_INT32 = (-(2**31), 2**31 - 1)


def _fail(key: str, expected: str, value: Any) -> ScenarioError:
    return ScenarioError(f"problem.{key}", f"must be {expected}, got {got(value)}")


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _number(key: str, value: Any) -> float:
    if not _is_real(value):
        raise _fail(key, NUMBER, value)
    return real(value)


def _integer(key: str, value: Any) -> int:
    if not _is_integer(value):
        raise _fail(key, INTEGER, value)
    v = int(value)
    if not _INT32[0] <= v <= _INT32[1]:
        raise ScenarioError(f"problem.{key}", f"must be an integer in [-2^31, 2^31 - 1], got {got(value)}")
    return v


def _array(key: str, value: Any, shape: tuple, integer: bool) -> np.ndarray:
    """A float64 (int32 with ``integer``) array of ``shape`` (-1: any length in [1, 64])."""
    expected = (f"an array of {'integers' if integer else 'numbers'}" if len(shape) == 1 and shape[0] < 0 else
                VEC2 if shape == (2,) else "an (n, 2) array of numbers")
    if isinstance(value, (str, bytes, Mapping)) or value is None:
        raise _fail(key, expected, value)
    if isinstance(value, np.ndarray) and value.dtype.kind != "O":  # (object arrays: element by element below)
        if value.dtype.kind not in ("iu" if integer else "iuf"):
            raise _fail(key, expected, value)
        arr = value
    else:  # a (nested) list: every element a number of the right type
        try:
            arr = np.asarray(value, dtype=object)
        except (ValueError, TypeError):
            raise _fail(key, expected, value) from None
        if not all((_is_integer if integer else _is_real)(v) for v in arr.reshape(-1)):
            raise _fail(key, expected, value)
        if not integer and arr.size:
            arr = np.vectorize(real, otypes=[float])(arr)
    if arr.ndim != len(shape) or any(s >= 0 and n != s for n, s in zip(arr.shape, shape)):
        raise ScenarioError(f"problem.{key}", f"must be {expected}, got an array of shape {tuple(arr.shape)}")
    if integer:
        if arr.size and (int(np.min(arr)) < _INT32[0] or int(np.max(arr)) > _INT32[1]):
            raise ScenarioError(f"problem.{key}", "must hold integers in [-2^31, 2^31 - 1]")
        return np.ascontiguousarray(arr, dtype=np.int32)
    return np.ascontiguousarray(arr, dtype=float)


def core_problem(ctx: Any, *, need_horizon: bool = True) -> Dict[str, Any]:
    """The problem as the bindings take it (floats, ints, bools, float64 arrays, int32
    ``horizon_phase``), after checking every key (see the module docstring).

    ``need_horizon``: the horizon keys are required (the NMPC); without it they are optional but
    still all-or-none.
    """
    if not isinstance(ctx, Mapping):
        raise ScenarioError("problem", f"must be a dict of ControllerInput fields, got {got(ctx)}")
    check_nesting(ctx, "problem", limit=3, needed="a problem is a dict of numbers, vectors and (n, 2) arrays")
    valid = list(INPUT_KEYS) + list(OPTIONAL_KEYS) + list(HORIZON_KEYS) + [HORIZON_DOUBLE_SUPPORT, *PHASE_TABLE,
                                                                             PHASE_TABLE_DOUBLE_SUPPORT,
                                                                             DISTURBANCE_ESTIMATE]
    for k in ctx:
        if not isinstance(k, str) or k not in valid:
            raise unknown_key_error(f"problem.{k}", str(k), valid)
    given = [k for k in HORIZON_KEYS if k in ctx]
    required = list(INPUT_KEYS) + (list(HORIZON_KEYS) if need_horizon or given else [])
    for k in required:
        if k not in ctx:
            why = " (the horizon keys go together; the NMPC needs its reference over the horizon)" \
                if k in HORIZON_KEYS else ""
            raise ScenarioError(f"problem.{k}", f"required key missing{why}")
    out: Dict[str, Any] = {}
    for k, kind in INPUT_KEYS.items():
        v = ctx[k]
        if kind == NUMBER:
            out[k] = _number(k, v)
        elif kind == INTEGER:
            out[k] = _integer(k, v)
        elif kind == BOOLEAN:
            if not isinstance(v, (bool, np.bool_)):
                raise _fail(k, BOOLEAN, v)
            out[k] = bool(v)
        else:
            out[k] = _array(k, v, (2,), integer=False)
    for k, default in OPTIONAL_KEYS.items():
        out[k] = _array(k, ctx[k], (2,), integer=False) if k in ctx else np.array(default, dtype=float)
    if DISTURBANCE_ESTIMATE in ctx:
        out[DISTURBANCE_ESTIMATE] = _array(DISTURBANCE_ESTIMATE, ctx[DISTURBANCE_ESTIMATE], (2,), integer=False)
    if "horizon_dcm" in required:
        out["horizon_stage_time"] = _number("horizon_stage_time", ctx["horizon_stage_time"])
        rows = None
        for k, kind in HORIZON_ARRAYS.items():
            shape = (-1, 2) if kind == "rows" else (-1,)
            arr = _array(k, ctx[k], shape, integer=kind == INTEGER)
            n = arr.shape[0]
            if not 1 <= n <= MAX_ROWS:
                raise ScenarioError(f"problem.{k}", f"must have 1 to {MAX_ROWS} rows, got {n}")
            if rows is not None and n != rows:
                raise ScenarioError(f"problem.{k}", f"must have as many rows as problem.horizon_dcm ({rows}), got {n}")
            rows = n
            out[k] = arr
        if HORIZON_DOUBLE_SUPPORT in ctx:
            out[HORIZON_DOUBLE_SUPPORT] = _bools(HORIZON_DOUBLE_SUPPORT, ctx[HORIZON_DOUBLE_SUPPORT], rows)
        if any(k in ctx for k in (*PHASE_TABLE, PHASE_TABLE_DOUBLE_SUPPORT)):
            for k in PHASE_TABLE:
                if k not in ctx:
                    raise ScenarioError(f"problem.{k}", "required key missing (the phase-table keys go together)")
            foot = _array(PHASE_TABLE[0], ctx[PHASE_TABLE[0]], (-1, 2), integer=False)
            m = foot.shape[0]
            if not 1 <= m <= MAX_PHASE_TABLE:
                raise ScenarioError(f"problem.{PHASE_TABLE[0]}", f"must have 1 to {MAX_PHASE_TABLE} rows, got {m}")
            dur = _array(PHASE_TABLE[1], ctx[PHASE_TABLE[1]], (-1,), integer=False)
            if dur.shape[0] != m:
                raise ScenarioError(f"problem.{PHASE_TABLE[1]}", f"must have as many rows as "
                                    f"problem.{PHASE_TABLE[0]} ({m}), got {dur.shape[0]}")
            out[PHASE_TABLE[0]], out[PHASE_TABLE[1]] = foot, dur
            if PHASE_TABLE_DOUBLE_SUPPORT in ctx:
                out[PHASE_TABLE_DOUBLE_SUPPORT] = _bools(PHASE_TABLE_DOUBLE_SUPPORT, ctx[PHASE_TABLE_DOUBLE_SUPPORT], m)
    elif HORIZON_DOUBLE_SUPPORT in ctx:
        raise ScenarioError(f"problem.{HORIZON_DOUBLE_SUPPORT}", "needs the other horizon keys (problem.horizon_dcm, ...)")
    return out


def hip_command_interval(problem: Mapping[str, Any], return_kp: float, return_kd: float):
    """(lo, hi) of the hip command [rad/s^2] (roll, pitch) a controller with return PD gains
    ``return_kp`` [1/s^2], ``return_kd`` [1/s] may give for ``problem`` (as the C++
    ``hip_command_interval``): the torso's interval minus pd = -kp angle - kd rate, intersected with
    the compatible ``hip_accel_min/max``; where they do not overlap, the torso's interval."""
    get = lambda k: np.asarray(problem.get(k, OPTIONAL_KEYS[k]), dtype=float)  # noqa: E731
    pd = -return_kp * np.asarray(problem["torso_angle"], float) - return_kd * np.asarray(problem["torso_velocity"], float)
    tlo, thi = get("torso_accel_min") - pd, get("torso_accel_max") - pd
    lo, hi = np.maximum(tlo, get("hip_accel_min")), np.minimum(thi, get("hip_accel_max"))
    apart = ~(lo <= hi)
    lo[apart], hi[apart] = tlo[apart], thi[apart]
    return lo, hi


def _bools(key: str, value: Any, rows: Any) -> np.ndarray:
    """A 1-D array of booleans with one entry per horizon stage."""
    items = list(value) if isinstance(value, (list, tuple, np.ndarray)) else None
    if items is None or any(not isinstance(v, (bool, np.bool_)) for v in items) or \
            (isinstance(value, np.ndarray) and value.ndim != 1):
        raise _fail(key, "a 1-D array of true/false", value)
    if len(items) != rows:
        raise ScenarioError(f"problem.{key}", f"must have as many rows as problem.horizon_dcm ({rows}), got {len(items)}")
    return np.array(items, dtype=bool)
