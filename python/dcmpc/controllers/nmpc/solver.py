"""``NMPC``: the compiled NMPC controller, one problem at a time (numpy in, numpy out).

Example::

    problems, result, _ = dcmpc.record_problems({"controller": {"type": "nmpc"}}, every=50)
    mpc = dcmpc.NMPC("flat-foot", max_sqp_iterations=50, sqp_tolerance=1e-12)
    mpc.reset()                                  # cold start
    sol = mpc.solve(problems[0])
    sol.zmp_offset, sol.step_time_change         # stage-0 command [m], [s]
    sol.stages.step_time_change                  # every stage's delta T [s]

Stage layout of the full decision vector (11 per stage, ``formulation.hpp``):
``[xi_{i+1} (x, y) | p_c (x, y) | delta_u (x, y) | delta_b (x, y) | delta_T | theta''_roll | theta''_pitch]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np

from ... import _core
from ...errors import ScenarioError
from ...scenario import load_scenario
from ...schema import ROBOT
from . import config
from .problem import core_problem

STAGE_SIZE = 11


def _as_dict(ctx: Any) -> Any:
    """A bound ControllerInput as its problem dict; anything else unchanged (checked by core_problem)."""
    return ctx.to_dict() if isinstance(ctx, _core.ControllerInput) else ctx


@dataclass(frozen=True)
class Stages:
    """Per-stage values, row i = stage i = 0..H-1 (all numpy arrays).

    Attributes:
        dcm_error: (H, 2) predicted DCM error after stage i, xi_{i+1} [m].
        zmp_offset: (H, 2) control ZMP p_c relative to the support foot [m].
        step_position_change: (H, 2) delta u [m].
        dcm_offset_change: (H, 2) delta b [m].
        step_time_change: (H,) delta T [s].
        hip_acceleration: (H, 2) body angular acceleration (roll, pitch) [rad/s^2].
    """

    dcm_error: np.ndarray
    zmp_offset: np.ndarray
    step_position_change: np.ndarray
    dcm_offset_change: np.ndarray
    step_time_change: np.ndarray
    hip_acceleration: np.ndarray

    @classmethod
    def from_vector(cls, v: Any) -> "Stages":
        m = np.asarray(v, dtype=float).reshape(-1, STAGE_SIZE)
        return cls(m[:, 0:2].copy(), m[:, 2:4].copy(), m[:, 4:6].copy(), m[:, 6:8].copy(), m[:, 8].copy(),
                   m[:, 9:11].copy())

    def to_vector(self) -> np.ndarray:
        """The stage-wise 11H vector again."""
        m = np.column_stack([self.dcm_error, self.zmp_offset, self.step_position_change, self.dcm_offset_change,
                             self.step_time_change, self.hip_acceleration])
        return m.reshape(-1)


@dataclass(frozen=True)
class Solution:
    """Result of :meth:`NMPC.solve`.

    Attributes:
        zmp_offset, hip_acceleration (roll, pitch), step_position_change, dcm_offset_change:
            the stage-0 command, (2,) arrays [m, rad/s^2, m, m]; projected onto stage 0's bounds.
        step_time_change: stage-0 delta T [s].
        status: "ok", "iteration_cap", "qp_failure", "invalid_input" or "time_budget_exceeded" (the
            ``time_budget`` was spent; the command is the last feasible iterate).
        input_error: with "invalid_input", the broken rule in one line (field, rule, value, allowed
            range; :meth:`NMPC.validate`); "" otherwise.
        sqp_iterations, qp_iterations: iterations of this call.
        residual: max |equality residual| at the solution; last_step: size of the last SQP step.
        stages: every stage's values (:class:`Stages`); lower, upper: their bounds.
        vector, lower_vector, upper_vector: the same as stage-wise 11H vectors; with the multi-step lookahead
            (``lookahead_steps`` = N > 0) followed by 5 N H entries, per stage i and later step j (block N i + j):
            delta u^j (x, y) [m], delta T^j [s], delta b^j (x, y) [m] (formulation.hpp).
        time_lever: (H,) E_i; dcm_ref_lever: (H, 2) r_i [m]; alpha, beta: the stage map
            xi_{i+1} = alpha xi_i - beta c_i (formulation.hpp).
    """

    zmp_offset: np.ndarray
    hip_acceleration: np.ndarray
    step_position_change: np.ndarray
    step_time_change: float
    dcm_offset_change: np.ndarray
    status: str
    sqp_iterations: int
    qp_iterations: int
    residual: float
    last_step: float
    stages: Stages
    lower: Stages
    upper: Stages
    vector: np.ndarray
    lower_vector: np.ndarray
    upper_vector: np.ndarray
    time_lever: np.ndarray
    dcm_ref_lever: np.ndarray
    alpha: float
    beta: float
    input_error: str = ""

    @classmethod
    def from_core(cls, d: Mapping[str, Any]) -> "Solution":
        vec = lambda k: np.asarray(d[k], dtype=float).copy()  # noqa: E731
        H = len(d["time_lever"])
        # the H stage blocks (with the multi-step lookahead the later steps' blocks follow them in ``vector``)
        stages = lambda k: np.asarray(d[k], dtype=float)[:STAGE_SIZE * H]  # noqa: E731
        return cls(vec("zmp_offset"), vec("hip_acceleration"), vec("step_position_change"),
                   float(d["step_time_change"]), vec("dcm_offset_change"), str(d["status"]), int(d["sqp_iterations"]),
                   int(d["qp_iterations"]), float(d["residual"]), float(d["last_step"]),
                   Stages.from_vector(stages("solution")), Stages.from_vector(stages("lower")),
                   Stages.from_vector(stages("upper")),
                   vec("solution"), vec("lower"), vec("upper"), vec("time_lever"), vec("dcm_ref_lever"),
                   float(d["alpha"]), float(d["beta"]), str(d.get("input_error", "")))


def _robot_table(robot: Any) -> Optional[dict]:
    if robot is None or isinstance(robot, Mapping):
        return dict(robot) if robot else None
    if isinstance(robot, _core.RobotParameters):
        return {k: getattr(robot, k) for k in ROBOT.fields}
    raise ScenarioError("robot", "must be a dict of [robot] keys or a _core.RobotParameters, got "
                        + type(robot).__name__)


class NMPC:
    """The seamless-reaction NMPC (``_core.NmpcController``) for single problems.

    Args:
        preset_or_params: a Table I preset name (``dcmpc presets``) or a ready ``_core.NmpcParameters``.
        variant: "consistent" (default) or "reference".
        disable: strategies whose bounds are zero: "ankle", "hip", "step-position", "step-timing".
        robot: ``[robot]`` keys (dict) or a ``_core.RobotParameters``; default: the preset's robot.
        qp_backend: "riccati" (default), "active-set" or "proxqp".
        simulation: ``[simulation]`` keys (``horizon_stage_time`` is the NMPC's stage time).
        **controller_keys: other ``[controller]`` keys of the nmpc type: ``horizon``,
            ``max_sqp_iterations``, ``sqp_tolerance``, ``time_budget``, ``weights={...}``, ``limits={...}``.

    With a ``_core.NmpcParameters``, only ``variant``, ``disable`` and ``qp_backend`` may be given
    (applied on top of it).

    Raises:
        ScenarioError: invalid keys or values (same messages as scenario files).
    """

    def __init__(self, preset_or_params: Union[str, Any] = config.DEFAULT_PRESET, variant: Optional[str] = None,
                 disable: Sequence[str] = (), robot: Any = None, *, qp_backend: str = "riccati",
                 simulation: Optional[Mapping[str, Any]] = None, **controller_keys: Any):
        if isinstance(preset_or_params, _core.NmpcParameters):
            if robot is not None or simulation is not None or controller_keys:
                raise TypeError("NMPC(params): robot, simulation and controller keys apply to presets only")
            p = preset_or_params
            if variant is not None:
                p.variant = getattr(_core.NmpcVariant, config.KEYS["variant"].parse(variant, "variant"))
            for name in config.KEYS["disable"].parse(list(disable), "disable"):
                setattr(p, config.DISABLE_FLAGS[name], True)
            self.scenario = None
        else:
            table = {"type": "nmpc", "preset": preset_or_params, "disable": list(disable), "qp_backend": qp_backend,
                     **controller_keys}
            if variant is not None:
                table["variant"] = variant
            raw = {"controller": table}
            if robot is not None:
                raw["robot"] = _robot_table(robot)
            if simulation is not None:
                raw["simulation"] = dict(simulation)
            self.scenario = load_scenario(raw)
            core = self.scenario.core_parameters()
            p = config.parameters(self.scenario.controller, core.robot, core.settings)
        backend = config.KEYS["qp_backend"].parse(qp_backend, "qp_backend")
        message = p.validate()
        if message:
            raise ScenarioError.from_message(message)
        self.parameters = p
        self.controller = _core.NmpcController(p, config.BACKENDS[backend])

    @property
    def horizon(self) -> int:
        """Number of stages H."""
        return self.controller.horizon_length()

    @property
    def variant(self) -> str:
        return self.parameters.variant.name

    def reset(self) -> None:
        """Forget the warm start and the previous plan (the next solve is a cold start)."""
        self.controller.reset()

    def solve(self, ctx: Union[Mapping[str, Any], "_core.ControllerInput"]) -> Solution:
        """Solve one problem: a dict as ``record_problems`` returns, or a bound
        :class:`dcmpc.ControllerInput` (converted with its ``to_dict()``, then checked the same way).

        Raises:
            ScenarioError: a missing or unknown key, or a value of the wrong type or shape, naming
                the key (:mod:`dcmpc.controllers.nmpc.problem`); out-of-range numbers give ``status == "invalid_input"``.
        """
        return Solution.from_core(self.controller.solve(core_problem(_as_dict(ctx))))

    def validate(self, ctx: Union[Mapping[str, Any], "_core.ControllerInput"]) -> str:
        """What is wrong with a problem for this controller, in one line naming the field, the rule,
        the value and the allowed range (``"horizon.stage_time: must equal NmpcParameters::stage_time
        = 0.025 s, got 0.02"``); "" when :meth:`solve` accepts it. The C++ ``validate_input``.

        Raises:
            ScenarioError: as :meth:`solve` for missing/unknown keys and wrong types.
        """
        return str(self.controller.validate_input(core_problem(_as_dict(ctx))))

    def describe(self) -> Dict[str, Any]:
        """The effective parameters as plain data."""
        return config.describe(self.parameters)

    def __repr__(self) -> str:
        return f"<NMPC {self.variant}, H = {self.horizon}>"
