"""The ``baseline`` controller type: TOML keys, presets and the ``_core.BaselineParameters`` builder.

The sequential push-recovery controller of Jeong et al. 2019 as reconstructed in
``docs/baseline.md`` (C++: ``include/dcmpc/controllers/baseline.hpp``). ``[controller]`` keys (besides ``type = "baseline"``)::

    preset = "baseline-flat-foot"   # a baseline preset (controller_type = "baseline" in the file)
    ankle_law = "deadbeat-ref"      # stage 1: deadbeat-ref (default), deadbeat-prev, proportional
    ankle_gain = 3.0                # gain of the proportional law
    [controller.weights]            # step_position, dcm_offset, step_time (w_dT), hip (roll, pitch)
    step_time = 100.0
    [controller.limits]             # the NmpcLimits fields, same ranges as for nmpc
    step_time_change_min = -0.2

Resolution (:func:`parameters`): ``BaselineParameters()``; ``omega = robot.omega()``,
``cmp_per_hip_accel = (inertia_roll, inertia_pitch) / (mass gravity)``, ``return_kp/kd =
robot.torso.return_kp/kd`` when ``simulation.torso_return_pd`` is on (else 0: the baseline's
return-to-upright reference must match what the loop adds), ``limits.zmp_offset_max = (foot_length
/ 2, foot_width / 2)``; then the preset's and the scenario's weights/limits (preset below scenario).
``nmpc`` presets are rejected here and ``baseline`` presets by ``nmpc`` (error naming the key).
"""
from __future__ import annotations

import copy
import functools
import math
from typing import Any, Dict, Mapping


from ... import _core, presets
from ...fields import Choice, Float, Table
from ...schema import GAIT, ROBOT, SIMULATION
from ..nmpc import config as nmpc_config
from ..registry import ControllerType, register

NAME = "baseline"
DEFAULT_PRESET = "baseline-flat-foot"
#: TOML value -> _core.BaselineAnkleLaw
ANKLE_LAWS = {"deadbeat-ref": _core.BaselineAnkleLaw.deadbeat_ref,
              "deadbeat-prev": _core.BaselineAnkleLaw.deadbeat_prev,
              "proportional": _core.BaselineAnkleLaw.proportional}

WEIGHTS = Table(
    "controller.weights",
    {k: nmpc_config.WEIGHTS.fields[k] for k in ("step_position", "dcm_offset", "step_time", "hip")},
    doc="baseline QP weights (w_du, w_db, w_dT -> w_tau = w_dT / (omega tau_ref)^2, hip); unset: the preset's, "
        "else the C++ defaults (Table I flat foot)",
)
LIMITS = Table("controller.limits", dict(nmpc_config.LIMITS.fields),
               doc="baseline bounds (the NMPC's, eqs. (8)-(12)); unset: the preset's, else the C++ defaults")

KEYS = {
    "preset": presets.PresetChoice(DEFAULT_PRESET, "baseline preset (controller_type = \"baseline\")",
                                   choices=presets.names(NAME), controller_type=NAME),
    "ankle_law": Choice("deadbeat-ref", "stage-1 law: dead-beat to the planned touchdown (tau_ref), dead-beat "
                        "with the previous step time (tau_prev), or proportional (ankle_gain * DCM error)",
                        choices=tuple(ANKLE_LAWS)),
    "ankle_gain": Float(3.0, "gain of the proportional stage-1 law (unused by the dead-beat laws)", "",
                        lo=0.0, hi=100.0),
}
SUBTABLES = {"weights": WEIGHTS, "limits": LIMITS}

#: What a baseline preset's [controller] table may hold.
_PRESET_CONTROLLER = Table("controller", {k: f for k, f in KEYS.items() if k != "preset"}, SUBTABLES)


@functools.lru_cache(maxsize=None)
def load_preset(name: str) -> presets.PresetFile:
    """Read and validate one packaged baseline preset (errors name the file)."""
    return presets.load_for(name, NAME, ("type", "preset"),
                            {"robot": ROBOT, "gait": GAIT, "simulation": SIMULATION, "controller": _PRESET_CONTROLLER})


def underlay(raw: Mapping[str, Any]) -> Dict[str, dict]:
    """The preset's raw tables, placed below the scenario."""
    name = KEYS["preset"].parse(raw.get("preset", DEFAULT_PRESET), "controller.preset")
    return copy.deepcopy(load_preset(name).tables)


def parameters(params: Mapping[str, Any], robot: Any, settings: Any) -> Any:
    """``_core.BaselineParameters`` from validated ``[controller]`` values, a ``_core.RobotParameters``
    and a ``_core.LoopSettings`` (see the module docstring)."""
    p = _core.BaselineParameters()
    p.ankle_law = ANKLE_LAWS[params.get("ankle_law", "deadbeat-ref")]
    p.ankle_gain = params.get("ankle_gain", 3.0)
    nmpc_config.apply_return_pd(p, robot, settings)
    nmpc_config.apply_robot_and_tables(p, robot, params)
    return p


def step_time_weight_tau(p: Any, step_duration: float) -> float:
    """The QP's weight on tau = e^{omega T}: w_tau = w_dT / (omega tau_ref)^2 (tau_ref = e^{omega T_ref})."""
    tau_ref = math.exp(p.omega * step_duration)
    return p.weights.step_time / (p.omega * tau_ref) ** 2


def describe(p: Any, step_duration: float) -> Dict[str, Any]:
    """The effective ``BaselineParameters`` as plain JSON data (for summary.json)."""
    def vec(v):
        return [float(x) for x in v]

    w, lim = p.weights, p.limits
    return {
        "ankle_law": p.ankle_law.name.replace("_", "-"), "ankle_gain": p.ankle_gain, "omega_per_s": p.omega,
        "cmp_per_hip_accel": vec(p.cmp_per_hip_accel), "return_kp": p.return_kp, "return_kd": p.return_kd,
        "max_qp_iterations": p.max_qp_iterations,
        "weights": {"step_position": vec(w.step_position), "dcm_offset": vec(w.dcm_offset),
                    "step_time": w.step_time, "hip": vec(w.hip),
                    "step_time_tau": step_time_weight_tau(p, step_duration)},
        "limits": {"zmp_offset_max": vec(lim.zmp_offset_max),
                   "step_position_change_max": vec(lim.step_position_change_max),
                   "hip_accel_max": vec(lim.hip_accel_max), "step_time_change_min": lim.step_time_change_min,
                   "step_time_change_max": lim.step_time_change_max, "foot_speed_max": vec(lim.foot_speed_max)},
    }


def _build(params: Dict[str, Any], context) -> Any:
    return _core.BaselineController(parameters(params, context.robot, context.settings))


def _summary(params: Dict[str, Any], scenario: Any) -> Dict[str, Any]:
    core = scenario.core_parameters()
    p = parameters(params, core.robot, core.settings)
    # not "preset"/"variant": those summary keys mean the nmpc's
    return {"baseline_preset": params["preset"], "ankle_law": params["ankle_law"],
            "baseline_parameters": describe(p, core.gait.step_duration)}


ENTRY = register(ControllerType(
    name=NAME,
    description="sequential baseline (Jeong 2019): ankle first, then one single-step QP (hip, step position, timing)",
    keys=KEYS,
    subtables=SUBTABLES,
    build=_build,
    underlay=underlay,
    summary=_summary,
    parameters=parameters,
    order=30,
))
