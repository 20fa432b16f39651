"""The ``nmpc`` controller type: TOML keys, Table I presets and the ``_core.NmpcParameters`` builder.

``[controller]`` keys (besides ``type = "nmpc"``)::

    preset = "flat-foot"        # a Table I preset (dcmpc presets lists them)
    variant = "consistent"      # or "reference" (the released MATLAB code; never the default)
    disable = ["step-timing"]   # strategies whose bounds are set to zero: ankle, hip,
                                # step-position, step-timing
    qp_backend = "riccati"      # or "active-set", "proxqp"
    horizon = 15                # optional overrides: H, SQP cap, SQP tolerance
    max_sqp_iterations = 3
    sqp_tolerance = 1e-5
    time_budget = 0.0           # wall-clock budget per call [s], 0 = off
    predictive_prepare = false  # prepare() solves at the predicted DCM error (opt-in)
    kkt_stop = true             # stop the SQP when the relinearised sub-QP keeps the iterate (docs/solver.md)
    qp_fallback_iterations = 20  # riccati: interior-point iterations after a sub-QP's budget (0 = off)
    predicted_stop = true       # stop one SQP iteration early when the next step is predicted below the tolerance
    terminal_capture = false    # the terminal capture condition (consistent variant; docs/formulation.md)
    terminal_capture_weight = 1e5
    terminal_capture_steps = 100  # N of the N-step capture bound
    terminal_capture_stages = 1   # the term on the last K stages
    step_box_in_stance_axes = false  # ablation: the delta u box in the stance foot's axes
    lookahead_steps = 0         # multi-step lookahead: N later steps per stage (consistent variant)
    lookahead_slack_at_end = false      # with the lookahead: w_db only on the chain's last delta b
    lookahead_slack_normalised = false  # with the lookahead: later delta b^j weighted w_db / (E^1..E^j)^2
    lookahead_capture = false   # with the lookahead: the capture term on the chain's last delta b
    lookahead_capture_ankles = true  # its bound credits the later steps' ankles
    disturbance_stages = 0      # disturbance feedforward over the first K stages (consistent variant)
    disturbance_filter_time = 0.0  # with it: low-pass time constant of the estimate [s]
    adapted_offset = 0          # delta b against the periodic gait's offset at T + delta T (1: stride, 2: speed)
    [controller.weights]        # optional: any NmpcWeights field (eq. (4), no factor 1/2)
    zmp_offset = [10.0, 50.0]
    [controller.limits]         # optional: any NmpcLimits field (eqs. (8)-(12)), SI units
    step_time_change_min = -0.2

2-vectors are ``[x, y]``; hip values are ``[roll, pitch]``. Ranges and units are those of
``include/dcmpc/controllers/nmpc/nmpc_parameters.hpp``.

Resolution (builder :func:`parameters`): start from ``NmpcParameters()`` (consistent) or
``NmpcParameters.reference_defaults()`` (reference: H = 20, cold start, ||dv|| < 1, <= 101 QPs);
``omega = robot.omega()``, ``cmp_per_hip_accel = (inertia_roll, inertia_pitch) / (mass gravity)``,
``stage_time = simulation.horizon_stage_time`` (the Delta of the DCM-reference window),
``limits.zmp_offset_max = (foot_length / 2, foot_width / 2)``; then the preset's and the scenario's
``weights``/``limits``/``horizon``/... (the preset sits below the scenario). With the reference
variant the preset's solver keys (``horizon``, ``max_sqp_iterations``, ``sqp_tolerance``) are not
used, only its weights and limits, and the loop settings of the released code are placed below the
scenario: ``carry_step_change_over_touchdown = true``, ``integrator_scale = 1.0``,
``torso_return_pd = true`` (explicit scenario values or flags win).
"""
from __future__ import annotations

import copy
import functools
from typing import Any, Dict, Mapping

import numpy as np

from ... import _core, presets
from ...fields import Bool, Choice, ChoiceSet, Float, Int, Table, Vec2
from ...schema import GAIT, ROBOT, SIMULATION
from ..registry import BuildContext, ControllerType, register

DEFAULT_PRESET = "flat-foot"
VARIANTS = ("consistent", "reference")
STRATEGIES = ("ankle", "hip", "step-position", "step-timing")
#: sub-QP solvers: the stage-wise Riccati active set (default), the condensed dense active set,
#: ProxQP on the full sub-QP (all solve the same sub-QP; ProxQP is much slower in closed loop)
BACKENDS = {"active-set": _core.QpBackend.active_set, "riccati": _core.QpBackend.riccati,
            "proxqp": _core.QpBackend.proxqp}
#: ``disable`` entry -> NmpcParameters flag
DISABLE_FLAGS = {"ankle": "disable_ankle", "hip": "disable_hip", "step-position": "disable_step_position",
                 "step-timing": "disable_step_timing"}
#: Loop settings of the released code, placed below the scenario for the reference variant.
REFERENCE_LOOP_SETTINGS = {"carry_step_change_over_touchdown": True, "integrator_scale": 1.0, "torso_return_pd": True}
#: Preset keys the reference variant does not take (it keeps the released code's solver settings).
PRESET_SOLVER_KEYS = ("horizon", "max_sqp_iterations", "sqp_tolerance")

# weights: positive, within 16 orders of magnitude of each other (a double's precision)
_W = dict(lo=(1e-8, 1e-8), hi=(1e8, 1e8))
WEIGHTS = Table(
    "controller.weights",
    {
        "dcm_error": Vec2(None, "w_xi: DCM error (x, y)", "1/m^2", **_W),
        "zmp_offset": Vec2(None, "w_pc: control ZMP (x, y)", "1/m^2", **_W),
        "step_position": Vec2(None, "w_du: step-position change (x, y)", "1/m^2", **_W),
        "dcm_offset": Vec2(None, "w_db: DCM-offset change (x, y)", "1/m^2", **_W),
        "step_time": Float(None, "w_dT: step-time change", "1/s^2", lo=1e-8, hi=1e8),
        "hip": Vec2(None, "w_theta'': hip acceleration (roll, pitch)", "s^4/rad^2", names=("roll", "pitch"), **_W),
    },
    doc="NMPC cost weights (eq. (4)); unset: the preset's, else the C++ defaults (Table I flat foot)",
)

LIMITS = Table(
    "controller.limits",
    {
        # a limit is 0 (strategy off) or at least a physical resolution (the solver scales by the ranges)
        "zmp_offset_max": Vec2(None, "half support size for p_c (default: half the robot's foot)", "m",
                               lo=(0.0, 0.0), hi=(1.0, 1.0), tiny=1e-6),
        "step_position_change_max": Vec2(None, "delta u range (x, y)", "m", lo=(0.0, 0.0), hi=(2.0, 2.0), tiny=1e-6),
        "hip_accel_max": Vec2(None, "hip acceleration bound (roll, pitch)", "rad/s^2", lo=(0.0, 0.0),
                              hi=(1000.0, 1000.0), names=("roll", "pitch"), tiny=1e-6),
        "step_time_change_min": Float(None, "lowest delta T", "s", lo=-5.0, hi=-1e-4, special=(0.0,),
                                      special_doc="no shorter steps"),
        "step_time_change_max": Float(None, "highest delta T", "s", lo=1e-4, hi=5.0, special=(0.0,),
                                      special_doc="no longer steps"),
        "foot_speed_max": Vec2(None, "swing-foot speed limit of delta u (x, y)", "m/s", lo=(0.0, 0.0),
                               hi=(100.0, 100.0), tiny=1e-6),
    },
    doc="NMPC bounds (eqs. (8)-(12)); unset: the preset's, else the C++ defaults (Table I simulation)",
)

KEYS = {
    "preset": presets.PresetChoice(DEFAULT_PRESET, "Table I preset (see dcmpc presets)", choices=presets.names("nmpc"),
                                   controller_type="nmpc"),
    "variant": Choice("consistent", "consistent (default) or reference (the released MATLAB code)", choices=VARIANTS),
    "disable": ChoiceSet((), "strategies whose bounds are set to zero", choices=STRATEGIES),
    "qp_backend": Choice("riccati", "sub-QP solver", choices=tuple(BACKENDS)),
    "horizon": Int(None, "horizon length H (default: the preset's; reference variant: 20)", "", lo=1, hi=64),
    "max_sqp_iterations": Int(None, "SQP iteration cap (default 3; reference variant: 101)", "", lo=1, hi=200),
    "sqp_tolerance": Float(None, "SQP stop tolerance (default 1e-5 scaled; reference: 1 raw)", "", lo=1e-12, hi=10.0),
    "time_budget": Float(0.0, "wall-clock budget per controller call; when spent the last feasible iterate is "
                         "returned with status time_budget_exceeded (0 = off)", "s", lo=0.0, hi=1.0),
    "predictive_prepare": Bool(False, "prepare() also runs the SQP at the previous plan's predicted DCM error, so "
                               "that feedback() starts from it (opt-in; changes the commands)"),
    "kkt_stop": Bool(True, "stop the SQP as soon as the sub-QP relinearised at the new iterate provably has it as "
                     "its solution (no delta T moved, each at a bound with its multiplier's sign kept), "
                     "instead of one more iteration that would return it again (consistent variant)"),
    "qp_fallback_iterations": Int(20, "riccati backend: when a sub-QP reaches its iteration budget, this many "
                                  "interior-point iterations and one crossover sweep finish it (docs/solver.md); "
                                  "0 = off", "", lo=0, hi=100),
    "predicted_stop": Bool(True, "stop the SQP one iteration early when its step is below 3 sqp_tolerance and "
                           "shrinks so fast (30 s_k^2 / s_(k-1) below sqp_tolerance) that the next step is predicted "
                           "below the tolerance (consistent variant; false: the step test alone)"),
    "terminal_capture": Bool(False, "penalise the horizon's last end-of-step DCM offset outside the capture bound "
                                    "(consistent variant)"),
    "terminal_capture_weight": Float(1e5, "weight of the terminal capture condition", "1/m^2", lo=1e-8, hi=1e8),
    "step_box_in_stance_axes": Bool(False, "ablation: the step-change box in the stance foot's axes, not the "
                                           "landing foot's (docs/formulation.md)"),
    "terminal_capture_stages": Int(1, "the capture term on the last K stages (1: the terminal condition)", "",
                                   lo=1, hi=64),
    "terminal_capture_steps": Int(100, "later steps counted in the capture bound (N-step capture region)", "",
                                  lo=0, hi=100),
    "disturbance_stages": Int(0, "disturbance feedforward: the DCM error's unexplained change of the last control "
                                 "period, as a CMP shift, held over the first K stages (0 = off; consistent variant; "
                                 "docs/formulation.md)", "", lo=0, hi=64),
    "disturbance_filter_time": Float(0.0, "disturbance feedforward: time constant of a first-order low-pass on its "
                                          "estimate (0 = none)", "s", lo=0.0, hi=1.0),
    "adapted_offset": Int(0, "the end-of-step DCM offset delta b measured against the periodic gait's nominal "
                             "offset at the adapted step duration (1: at the nominal stride, 2: the forward "
                             "stride kept at the nominal walking speed; 0 = off; consistent variant, "
                             "lookahead_steps = 0; docs/formulation.md)", "", lo=0, hi=2),
    "lookahead_steps": Int(0, "multi-step lookahead: every stage also plans the N steps after its phase (their "
                              "delta u and delta T; consistent variant; docs/formulation.md)", "", lo=0, hi=2),
    "lookahead_slack_at_end": Bool(False, "with the lookahead: the slack weight w_db only on each stage's last "
                                          "planned later-step delta b (the stage's own delta b unweighted where a "
                                          "later step is planned; docs/formulation.md)"),
    "lookahead_slack_normalised": Bool(False, "with the lookahead: a later step's delta b^j weighted w_db / "
                                              "(E^1 ... E^j)^2, the offset counted back to the stage's touchdown "
                                              "(docs/formulation.md)"),
    "lookahead_capture": Bool(False, "with the lookahead: the capture term (terminal_capture_weight) on each stage's "
                                     "chain end, the last planned later step's delta b, outside the capture bound of "
                                     "the steps after it (terminal_capture_steps, terminal_capture_stages; "
                                     "docs/formulation.md)"),
    "lookahead_capture_ankles": Bool(True, "the chain-end capture bound credits the later steps' ankles "
                                           "(zmp_offset_max held over each later step)"),
}
SUBTABLES = {"weights": WEIGHTS, "limits": LIMITS}

#: What a preset's [controller] table may hold.
_PRESET_CONTROLLER = Table("controller", {k: f for k, f in KEYS.items() if k not in ("preset", "variant")}, SUBTABLES)


# ------------------------------------------------------------------------------------------ presets


@functools.lru_cache(maxsize=None)
def load_preset(name: str) -> presets.PresetFile:
    """Read and validate one packaged preset (same schema as scenarios; errors name the file)."""
    return presets.load_for(name, "nmpc", ("type", "preset", "variant"),
                            {"robot": ROBOT, "gait": GAIT, "simulation": SIMULATION, "controller": _PRESET_CONTROLLER})


def underlay(raw: Mapping[str, Any]) -> Dict[str, dict]:
    """Raw tables below the scenario: the preset's, plus the reference variant's loop settings."""
    name = KEYS["preset"].parse(raw.get("preset", DEFAULT_PRESET), "controller.preset")
    variant = KEYS["variant"].parse(raw.get("variant", "consistent"), "controller.variant")
    tables = copy.deepcopy(load_preset(name).tables)
    if variant == "reference":
        ctrl = tables.setdefault("controller", {})
        for k in PRESET_SOLVER_KEYS:
            ctrl.pop(k, None)
        tables.setdefault("simulation", {}).update(REFERENCE_LOOP_SETTINGS)
    return tables


# ------------------------------------------------------------------------------------------ builder


def _vec(value):
    return np.array(value, dtype=float) if isinstance(value, (tuple, list)) else value


def apply_robot_and_tables(p: Any, robot: Any, params: Mapping[str, Any]) -> None:
    """Fill the fields that nmpc and baseline parameters share: omega and the hip's CMP lever from
    the robot, the control-ZMP bound from its foot (half length, half width), then the
    ``[controller.weights]`` / ``[controller.limits]`` overrides."""
    p.omega = robot.omega()
    p.cmp_per_hip_accel = np.array([robot.inertia_roll, robot.inertia_pitch]) / (robot.mass * robot.gravity)
    weights = p.weights
    for k, v in params.get("weights", {}).items():
        setattr(weights, k, _vec(v))
    p.weights = weights
    limits = p.limits
    limits.zmp_offset_max = np.array([robot.foot_length / 2.0, robot.foot_width / 2.0])
    for k, v in params.get("limits", {}).items():
        setattr(limits, k, _vec(v))
    p.limits = limits


def apply_return_pd(p: Any, robot: Any, settings: Any) -> None:
    """The loop's return-to-upright PD gains (``robot.torso.return_kp/kd``; 0 when
    ``simulation.torso_return_pd`` is off): the controller predicts the CMP shift the loop adds."""
    on = settings.torso_return_pd
    p.return_kp = robot.torso.return_kp if on else 0.0
    p.return_kd = robot.torso.return_kd if on else 0.0


def parameters(params: Mapping[str, Any], robot: Any, settings: Any) -> Any:
    """``_core.NmpcParameters`` from validated ``[controller]`` values, a ``_core.RobotParameters``
    and a ``_core.LoopSettings`` (see the module docstring for the order of precedence)."""
    reference = params["variant"] == "reference"
    p = _core.NmpcParameters.reference_defaults() if reference else _core.NmpcParameters()
    p.variant = getattr(_core.NmpcVariant, params["variant"])
    p.stage_time = settings.horizon_stage_time
    for k in PRESET_SOLVER_KEYS:
        if params.get(k) is not None:
            setattr(p, k, params[k])
    p.time_budget = float(params.get("time_budget") or 0.0)
    p.predictive_prepare = bool(params.get("predictive_prepare", False))
    p.kkt_stop = bool(params.get("kkt_stop", True))
    p.qp_fallback_iterations = int(params.get("qp_fallback_iterations", 20))
    p.predicted_stop = bool(params.get("predicted_stop", True))
    apply_robot_and_tables(p, robot, params)
    apply_return_pd(p, robot, settings)
    for name in params.get("disable", ()):
        setattr(p, DISABLE_FLAGS[name], True)
    p.terminal_capture = bool(params.get("terminal_capture", False))
    if params.get("terminal_capture_weight") is not None:
        p.terminal_capture_weight = float(params["terminal_capture_weight"])
    p.step_box_in_stance_axes = bool(params.get("step_box_in_stance_axes", False))
    if params.get("terminal_capture_stages") is not None:
        p.terminal_capture_stages = int(params["terminal_capture_stages"])
    if params.get("terminal_capture_steps") is not None:
        p.terminal_capture_steps = int(params["terminal_capture_steps"])
    if params.get("lookahead_steps") is not None:
        p.lookahead_steps = int(params["lookahead_steps"])
    p.lookahead_slack_at_end = bool(params.get("lookahead_slack_at_end", False))
    p.lookahead_slack_normalised = bool(params.get("lookahead_slack_normalised", False))
    p.lookahead_capture = bool(params.get("lookahead_capture", False))
    p.lookahead_capture_ankles = bool(params.get("lookahead_capture_ankles", True))
    if params.get("disturbance_stages") is not None:
        p.disturbance_stages = int(params["disturbance_stages"])
    if params.get("disturbance_filter_time") is not None:
        p.disturbance_filter_time = float(params["disturbance_filter_time"])
    if params.get("adapted_offset") is not None:
        p.adapted_offset = int(params["adapted_offset"])
    return p


def describe(p: Any) -> Dict[str, Any]:
    """The effective ``NmpcParameters`` as plain JSON data (for summary.json)."""
    def vec(v):
        return [float(x) for x in v]

    w, lim = p.weights, p.limits
    return {
        "variant": p.variant.name, "horizon": p.horizon, "stage_time_s": p.stage_time,
        "max_sqp_iterations": p.max_sqp_iterations, "sqp_tolerance": p.sqp_tolerance,
        "max_qp_iterations": p.max_qp_iterations, "qp_tolerance": p.qp_tolerance, "warm_start": p.warm_start,
        "time_budget_s": p.time_budget, "predictive_prepare": p.predictive_prepare,
        "kkt_stop": p.kkt_stop, "qp_fallback_iterations": p.qp_fallback_iterations,
        "predicted_stop": p.predicted_stop,
        "omega_per_s": p.omega, "cmp_per_hip_accel": vec(p.cmp_per_hip_accel),
        "return_kp": p.return_kp, "return_kd": p.return_kd,
        "weights": {"dcm_error": vec(w.dcm_error), "zmp_offset": vec(w.zmp_offset),
                    "step_position": vec(w.step_position), "dcm_offset": vec(w.dcm_offset),
                    "step_time": w.step_time, "hip": vec(w.hip)},
        "limits": {"zmp_offset_max": vec(lim.zmp_offset_max),
                   "step_position_change_max": vec(lim.step_position_change_max),
                   "hip_accel_max": vec(lim.hip_accel_max), "step_time_change_min": lim.step_time_change_min,
                   "step_time_change_max": lim.step_time_change_max, "foot_speed_max": vec(lim.foot_speed_max)},
        "disabled": [s for s, flag in DISABLE_FLAGS.items() if getattr(p, flag)],
        "terminal_capture": p.terminal_capture, "terminal_capture_weight": p.terminal_capture_weight,
        "terminal_capture_steps": p.terminal_capture_steps, "terminal_capture_stages": p.terminal_capture_stages,
        "step_box_in_stance_axes": p.step_box_in_stance_axes, "lookahead_steps": p.lookahead_steps,
        "lookahead_slack_at_end": p.lookahead_slack_at_end,
        "lookahead_slack_normalised": p.lookahead_slack_normalised,
        "lookahead_capture": p.lookahead_capture, "lookahead_capture_ankles": p.lookahead_capture_ankles,
        "disturbance_stages": p.disturbance_stages,
        "disturbance_filter_time": p.disturbance_filter_time,
        "adapted_offset": p.adapted_offset,
    }


def _build(params: Dict[str, Any], context: BuildContext):
    return _core.NmpcController(parameters(params, context.robot, context.settings), BACKENDS[params["qp_backend"]])


def _summary(params: Dict[str, Any], scenario: Any) -> Dict[str, Any]:
    core = scenario.core_parameters()
    return {"preset": params["preset"], "variant": params["variant"], "disabled": list(params["disable"]),
            "qp_backend": params["qp_backend"], "nmpc_parameters": describe(parameters(params, core.robot,
                                                                                       core.settings))}


ENTRY = register(ControllerType(
    name="nmpc",
    description="seamless-reaction NMPC (ankle, hip, step position and timing), Table I presets",
    keys=KEYS,
    subtables=SUBTABLES,
    build=_build,
    underlay=underlay,
    summary=_summary,
    parameters=parameters,
    order=20,
))
