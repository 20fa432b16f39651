"""One controller problem as a dict (what ``record_problems`` returns, what ``NMPC.solve`` takes):
its keys, their types and shapes, checked before the C++ core sees them.

Every key of ``ControllerInput`` is required but the optional ``OPTIONAL_INPUT_KEYS`` (the loop's
delta u interval, default -10 / +10 m: no limit); the horizon keys are required together (the NMPC
needs its DCM reference over the horizon). A missing or unknown key, a value of the wrong type or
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
    "zmp_offset_max": VEC2, "torso_angle": VEC2, "torso_velocity": VEC2, "hip_accel_min": VEC2,
    "hip_accel_max": VEC2, "previous_step_position_change": VEC2, "previous_step_time_change": NUMBER,
    "control_period": NUMBER,
}
#: optional (the C++ default when absent): the loop's delta u interval (minimum lateral foot distance)
OPTIONAL_INPUT_KEYS: Dict[str, str] = {"step_position_change_min": VEC2, "step_position_change_max": VEC2}
#: horizon arrays (n rows, 1 <= n <= 64) and their element kind; horizon_stage_time is a number
HORIZON_ARRAYS: Dict[str, str] = {"horizon_dcm": "rows", "horizon_foothold": "rows", "horizon_phase": INTEGER,
                                  "horizon_time_in_phase": NUMBER, "horizon_step_duration": NUMBER}
HORIZON_KEYS = ("horizon_stage_time", *HORIZON_ARRAYS)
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
    check_nesting(ctx, "problem", limit=3)
    valid = list(INPUT_KEYS) + list(OPTIONAL_INPUT_KEYS) + list(HORIZON_KEYS)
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
    for k in OPTIONAL_INPUT_KEYS:
        if k in ctx:
            out[k] = _array(k, ctx[k], (2,), integer=False)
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
    return out
