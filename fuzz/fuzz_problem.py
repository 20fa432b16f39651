"""atheris (libFuzzer for Python) harness of the Python problem API, ``dcmpc.NMPC(...).solve(dict)``.

The input bytes drive a FuzzedDataProvider that edits a problem recorded from a pushed walk: per
edit it picks a key (a valid one or a misspelt one) and either drops it or gives it a value of some
kind (a float, a huge integer, a bool, a string, None, a complex number, a list, an array of some
shape and dtype). Allowed outcomes: a Solution with a finite command inside the limits and a valid
status, or a one-line ``ScenarioError`` naming a ``problem.`` key. Anything else is a finding.

    python fuzz/fuzz_problem.py -max_total_time=60 build/fuzz/corpus/problem
(``scripts/fuzz`` runs it; needs ``pip install atheris`` and dcmpc importable.)
"""
import math
import sys

import atheris

with atheris.instrument_imports(include=["dcmpc"]):
    import numpy as np

    from dcmpc import NMPC, ScenarioError, record_problems
    from dcmpc.controllers.nmpc.problem import HORIZON_KEYS, INPUT_KEYS

KEYS = list(INPUT_KEYS) + list(HORIZON_KEYS)
PROBLEMS = record_problems({"controller": {"type": "nmpc"}, "push": {"force": [400.0, 100.0], "step": 2}},
                           every=700).problems
MPC = NMPC("flat-foot")
LIMITS = MPC.parameters.limits


def value(fdp):
    kind = fdp.ConsumeIntInRange(0, 9)
    if kind == 0:
        return fdp.ConsumeRegularFloat() if fdp.ConsumeBool() else fdp.ConsumeFloat()
    if kind == 1:
        return fdp.ConsumeInt(fdp.ConsumeIntInRange(1, 64))
    if kind == 2:
        return fdp.ConsumeBool()
    if kind == 3:
        return fdp.ConsumeUnicodeNoSurrogates(8)
    if kind == 4:
        return None
    if kind == 5:
        return complex(fdp.ConsumeFloat(), fdp.ConsumeFloat())
    if kind == 6:
        return [fdp.ConsumeFloat() for _ in range(fdp.ConsumeIntInRange(0, 3))]
    shape = tuple(fdp.ConsumeIntInRange(0, 3) for _ in range(fdp.ConsumeIntInRange(1, 2)))
    if kind == 9:
        return np.zeros(shape, dtype=bool)
    filled = np.full(shape, fdp.ConsumeFloat())
    return filled if kind == 7 else np.nan_to_num(filled).clip(-2**31, 2**31 - 1).astype(np.int32)


def TestOneInput(data: bytes):
    fdp = atheris.FuzzedDataProvider(data)
    problem = dict(PROBLEMS[fdp.ConsumeIntInRange(0, len(PROBLEMS) - 1)])
    for _ in range(fdp.ConsumeIntInRange(0, 4)):
        key = KEYS[fdp.ConsumeIntInRange(0, len(KEYS) - 1)]
        if fdp.ConsumeBool():
            key = key + fdp.ConsumeUnicodeNoSurrogates(2)
        if fdp.ConsumeIntInRange(0, 3) == 0:
            problem.pop(key, None)
        else:
            problem[key] = value(fdp)
    try:
        sol = MPC.solve(problem)
    except ScenarioError as exc:
        message = str(exc)
        if not message.startswith("problem") or "\n" in message:
            raise AssertionError(f"ScenarioError must be one line naming a problem key, got {message!r}")
        return
    if sol.status not in ("ok", "iteration_cap", "qp_failure", "invalid_input", "time_budget_exceeded"):
        raise AssertionError(f"unknown status {sol.status!r}")
    command = np.concatenate([sol.zmp_offset, sol.hip_acceleration, sol.step_position_change, sol.dcm_offset_change])
    if not np.all(np.isfinite(command)) or not math.isfinite(sol.step_time_change):
        raise AssertionError("non-finite command")
    if np.any(np.abs(sol.step_position_change) > np.asarray(LIMITS.step_position_change_max) + 1e-9):
        raise AssertionError("step change beyond its limit")


if __name__ == "__main__":
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()
