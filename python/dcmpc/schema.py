"""The scenario tables, their fields, ranges, units and defaults: the one place scenario defaults live.

Defaults are those of the released MATLAB code (github.com/DrcdKAIST/Gazelle_NMPC_controller: ``PARA.m``,
``main.m``, ``zmpTotal.m``, ``stepTimeTotal.m``)
and equal the C++ struct defaults (a test checks that they do). Ranges are those documented in the
C++ headers, except where the C++ layer is narrower in practice (``simulation.horizon_stage_time``,
see below). Cross-field rules (push step/time against the walk, control period against the tick, ...)
are checked in :mod:`dcmpc.scenario`; controller tables are defined by :mod:`dcmpc.controllers`.
"""
from __future__ import annotations

import math

from .fields import Bool, Choice, Float, Int, Table, TableList, Text, Vec2, Vec3

_DEG = math.pi / 180.0

TORSO = Table(
    "robot.torso",
    {
        # (roll, pitch) pairs: roll moves the CMP in y, pitch moves it in x.
        "angle_min": Vec2((-40 * _DEG, -30 * _DEG), "lowest torso angle (roll, pitch)", "rad",
                          lo=(-math.pi / 2, -math.pi / 2), hi=(0.0, 0.0), names=("roll", "pitch")),
        "angle_max": Vec2((40 * _DEG, 15 * _DEG), "highest torso angle (roll, pitch)", "rad",
                          lo=(0.0, 0.0), hi=(math.pi / 2, math.pi / 2), names=("roll", "pitch")),
        "velocity_max": Vec2((200 * _DEG, 200 * _DEG), "torso rate limit (roll, pitch)", "rad/s",
                             lo=(1e-9, 1e-9), hi=(100.0, 100.0), names=("roll", "pitch")),
        "accel_max": Vec2((1000 * _DEG, 1000 * _DEG), "torso (hip) acceleration limit (roll, pitch)", "rad/s^2",
                          lo=(0.0, 0.0), hi=(1000.0, 1000.0), names=("roll", "pitch")),
        "return_kp": Float(6.0, "return-to-upright PD stiffness", "1/s^2", lo=0.0, hi=1e4),
        "return_kd": Float(4.0, "return-to-upright PD damping", "1/s", lo=0.0, hi=1e3),
    },
    doc="torso (flywheel) limits and the return-to-upright PD",
)

ROBOT = Table(
    "robot",
    {
        # physical floors: below 0.1 kg or 0.1 m/s^2 the push acceleration F/m and the hip lever J/(m g)
        # overflow into meaningless (non-finite) walks
        "mass": Float(44.04, "total mass m", "kg", lo=0.1, hi=1000.0),
        "com_height": Float(0.74, "constant COM height z_c", "m", lo=0.05, hi=5.0, lo_open=True),
        "gravity": Float(9.81, "gravitational acceleration g", "m/s^2", lo=0.1, hi=100.0),
        "inertia_roll": Float(2.0, "body inertia about x (moves the CMP in y)", "kg m^2", lo=0.0, hi=1000.0),
        "inertia_pitch": Float(2.0, "body inertia about y (moves the CMP in x)", "kg m^2", lo=0.0, hi=1000.0),
        # a foot is 0 (point foot) or at least 1 mm: a 1e-300 m foot is a typo, and the controllers' scaling
        # divides by half the foot
        "foot_length": Float(0.18, "foot length l_F,x (0 = point foot)", "m", lo=1e-3, hi=1.0, special=(0.0,),
                             special_doc="point foot"),
        "foot_width": Float(0.13, "foot width l_F,y (0 = point foot)", "m", lo=1e-3, hi=1.0, special=(0.0,),
                            special_doc="point foot"),
        "pelvis_width": Float(0.22, "lateral distance between the feet at rest", "m", lo=0.01, hi=2.0),
        "min_foot_distance": Float(0.0, "least lateral distance of the landing foothold from the stance foothold "
                                   "on the swing side (bounds delta u; 0 = none)", "m", lo=0.0, hi=2.0),
        "step_change_hold_time": Float(0.0, "the last part of a single support in which the walker keeps the "
                                       "foothold change delta u it applied (the swing foot is landing; 0 = none)",
                                       "s", lo=0.0, hi=1.0),
    },
    subtables={"torso": TORSO},
    doc="LIPFM robot model",
)

#: One footstep of a plan given as data (C++ footstep_plan.hpp, Footstep); reachability and
#: alternation are checked against the previous feet in dcmpc.footsteps / C++ validate().
MAX_PLAN_STEPS = 10000  # C++ kMaxPlanSteps
MIN_DOUBLE_SUPPORT = 0.05  # C++ kMinDoubleSupport [s]: an intermediate double support is 0 or >= this
FOOTSTEP = Table(
    "gait.steps",
    {
        "foot": Choice(None, "the foot that lands (feet alternate)", choices=("left", "right")),
        "position": Vec2(None, "where it lands [x, y]", "m", lo=(-1e6, -1e6), hi=(1e6, 1e6)),
        "yaw": Float(0.0, "heading of the landed foot (from +x towards +y)", "rad", lo=-1e3, hi=1e3),
        # default: gait.step_duration (filled in by dcmpc.footsteps)
        "duration": Float(None, "single-support duration of this step (default gait.step_duration)", "s",
                          lo=0.2, hi=5.0),
        # default: gait.double_support; 0 or [0.05, 5] (C++ validate); step 0: unset or 0
        "double_support": Float(None, "double support before this step lifts off (default gait.double_support; "
                                "0: none, else >= 0.05; the first step follows gait's initial double support)", "s",
                                lo=0.0, hi=5.0),
    },
    doc="one footstep",
)

GAIT = Table(
    "gait",
    {
        "number_of_steps": Int(8, "steps after the initial half step (N)", "", lo=2, hi=200),
        "step_length": Float(0.15, "forward stride L of a full step", "m", lo=-1.0, hi=1.0),
        "step_width": Float(0.22, "lateral distance between footholds W", "m", lo=0.01, hi=1.0),
        "step_duration": Float(0.7, "nominal duration T of every phase", "s", lo=0.2, hi=5.0),
        "first_swing": Choice("left", "foot that swings first", choices=("left", "right")),
        "origin": Vec2((0.0, 0.0), "world position of the walk's starting centre", "m", lo=(-1e6, -1e6), hi=(1e6, 1e6)),
        # a footstep plan as data (instead of the straight walk of the keys above); the initial feet stand
        # at origin +- pelvis_width / 2 across the heading initial_yaw
        "double_support": Float(0.0, "double support before every step but the first (0: none, the support switches "
                                "at touchdown as in the released walk; else >= 0.05); a step may give its own",
                                "s", lo=0.0, hi=5.0),
        "steps": TableList(None, "footsteps of the walk ([[gait.steps]] tables: foot, position, yaw, duration, "
                           "double_support)",
                           table=FOOTSTEP, max_items=MAX_PLAN_STEPS),
        "steps_file": Text(None, "CSV footstep plan (foot,x,y,yaw,duration[,double_support]) instead of "
                           "[[gait.steps]]; relative to "
                           "the TOML file"),
        # continuous walking (C++ walking_loop.hpp ContinuousWalk, velocity_footsteps.hpp): steps of
        # step_duration and step_width from a velocity command until walk_duration, then a stop
        "walk_velocity": Vec3(None, "continuous walking: velocity command [vx, vy, yaw_rate] until gait.walk_duration",
                              "m/s, m/s, rad/s", lo=(-1.0, -0.5, -1.0), hi=(1.0, 0.5, 1.0),
                              names=("vx", "vy", "yaw_rate")),
        "walk_duration": Float(10.0, "continuous walking: walk time of the stop command", "s", lo=0.0, hi=600.0),
        "initial_yaw": Float(0.0, "heading of both feet before the walk starts", "rad", lo=-1e3, hi=1e3),
    },
    doc="walking pattern",
)

PUSH_FORCE_MAX = 1e5  # N, C++ disturbance.hpp
PUSH = Table(
    "push",
    {
        "force": Vec2((200.0, 0.0), "constant push force [fx, fy] (rectangular push)", "N", norm_max=PUSH_FORCE_MAX,
                      names=("fx", "fy")),
        # upper bound narrowed to gait.number_of_steps in scenario.py
        "step": Int(2, "step during which the push starts (step 0 = the half step)", "", lo=0, hi=200),
        # upper bound (open) narrowed to gait.step_duration in scenario.py
        "time": Float(0.0, "time since that step began", "s", lo=0.0, hi=5.0, hi_open=True),
        "duration": Float(0.05, "duration of the rectangular push", "s", lo=0.0, hi=10.0),
        "profile": Text(None, "CSV force profile (time,fx,fy) instead of force/duration; relative to the TOML file"),
        "at": Float(None, "absolute walk time of the push's start (instead of step and time)", "s", lo=0.0, hi=1e4),
    },
    doc="the external push (rectangular: force + duration, or a CSV profile)",
)

SIMULATION = Table(
    "simulation",
    {
        "tick": Float(0.001, "plant step and reference rate", "s", lo=1e-4, hi=0.01),
        # lower bound = tick and whole multiple of tick, checked in scenario.py
        "control_period": Float(0.001, "controller period (a whole multiple of tick)", "s", lo=1e-4, hi=0.05),
        # walking_loop.hpp allows 0.2 s, but the preview gains it is used for accept at most 0.1 s
        # (preview_control.hpp), so 0.1 s is the real upper bound.
        "horizon_stage_time": Float(0.025, "sampling of the DCM-reference horizon", "s", lo=1e-3, hi=0.1),
        # lower bound = max(tick, horizon_stage_time), checked in scenario.py
        "preview_time": Float(1.6, "preview length of both preview controllers", "s", lo=0.0, hi=10.0, lo_open=True),
        "preview_error_weight": Float(10.0, "preview control weight Q_e on the integrated ZMP error", "",
                                      lo=1e-8, hi=1e6),
        "preview_jerk_weight": Float(0.01, "preview control weight R on the jerk", "", lo=1e-8, hi=1e6),
        "integrator_scale": Float(-1.0, "factor on the 1 kHz integrator in the horizon predictor", "",
                                  lo=0.0, hi=1.0, special=(-1.0,), special_doc="automatic: tick/horizon_stage_time"),
        "carry_step_change_over_touchdown": Bool(False, "keep delta u of the last step after touchdown (released code)"),
        "torso_return_pd": Bool(True, "add the return-to-upright PD to the hip command"),
        "fall_dcm_error": Float(1.0, "fall when |DCM error| exceeds this", "m", lo=0.0, hi=100.0, lo_open=True),
        # the verdict (dcmpc.verdict): the final double support is extended until the walk is at rest
        "standing_time_max": Float(2.0, "longest extension of the final double support until the walk is at rest",
                                   "s", lo=0.0, hi=10.0),
        "rest_dcm_error": Float(0.005, "at rest: |DCM error| at most this, and the DCM this close to the final "
                                "support region", "m", lo=1e-4, hi=0.1),
        "final_stance_over_feet": Bool(True, "the final double support's reference ZMP at the centre between the "
                                       "feet where they landed (false: the plan's centre shifted by every applied "
                                       "step change, the last step's included)"),
        "retimed_reference": Bool(False, "after a touchdown at a changed step time, the reference restarts from "
                                  "the nominal pattern's state at the next phase's start (translated by the "
                                  "step changes so far); past a phase's nominal end its reference CMP stays on "
                                  "the foothold"),
    },
    doc="loop settings",
)

_WINDOW = dict(lo=0.0, hi=1e4)
FAULTS = Table(
    "faults",
    {
        # C++: simulation/fault_injection.hpp (FaultSettings); windows are [start, start + duration)
        # in the walk's time, a fault with duration 0 never happens.
        "measurement": Choice("none", "corruption of the measured DCM in its window",
                              choices=("none", "nan", "inf", "stale", "out_of_range")),
        "measurement_start": Float(0.0, "start of the measurement-fault window", "s", **_WINDOW),
        "measurement_duration": Float(0.0, "length of the measurement-fault window", "s", **_WINDOW),
        "out_of_range_value": Float(1e9, "measured DCM x during an out_of_range fault (beyond the input "
                                    "range of 1e7 m)", "m", lo=1e7, hi=1e300, lo_open=True),
        "noise_std": Vec2((0.0, 0.0), "standard deviation of Gaussian noise on the measured DCM", "m",
                          lo=(0.0, 0.0), hi=(1.0, 1.0)),
        "bias": Vec2((0.0, 0.0), "constant offset of the measured DCM", "m", lo=(-1.0, -1.0), hi=(1.0, 1.0)),
        "noise_start": Float(0.0, "start of the noise/bias window", "s", **_WINDOW),
        "noise_duration": Float(1e4, "length of the noise/bias window (default: the whole walk)", "s", **_WINDOW),
        "solver": Choice("none", "solver fault in its window (qp_failure, iteration_cap: nmpc and baseline only)",
                         choices=("none", "qp_failure", "iteration_cap", "overrun")),
        "solver_start": Float(0.0, "start of the solver-fault window", "s", **_WINDOW),
        "solver_duration": Float(0.0, "length of the solver-fault window", "s", **_WINDOW),
        "seed": Int(1, "seed of the noise generator", "", lo=0, hi=2**63 - 1),
    },
    doc="fault injection (testing): corrupted measurements, sensor noise, solver failures, overruns",
)
#: The bodies of the full-body commands (dcmpc fullbody simulate|max-push; the LIPFM walk ignores the table).
FULLBODY_ROBOTS = ("gazelle-like", "g1", "talos")
FULLBODY = Table(
    "fullbody",
    {
        "robot": Choice("gazelle-like", "the full-body model: gazelle-like (the paper's robot, position servos + IK) "
                        "or a humanoid from example-robot-data under the whole-body torque QP (g1, talos: their "
                        "derived LIPFM parameters and nominal gait replace [robot] and the gait's length, width and "
                        "duration)", choices=FULLBODY_ROBOTS),
    },
    doc="full-body simulation (MuJoCo; dcmpc fullbody): which body walks",
)

#: Controller types that solve a QP (the qp_failure and iteration_cap faults need one).
SOLVER_FAULT_CONTROLLERS = ("nmpc", "baseline")

#: Scenario tables in file order ("controller" is defined by dcmpc.controllers).
TABLES = {"robot": ROBOT, "gait": GAIT, "push": PUSH, "simulation": SIMULATION, "faults": FAULTS,
          "fullbody": FULLBODY}
TABLE_ORDER = ("robot", "gait", "push", "controller", "simulation", "faults", "fullbody")

#: Controller type when a scenario does not name one (and its keys imply none; see
#: dcmpc.controllers.type_name_of): the product, the seamless NMPC.
DEFAULT_CONTROLLER = "nmpc"

#: Guards against walks that would run for many minutes or exhaust memory (not physical limits):
#: ticks x preview samples (about 3.6 ns each on a 2020s laptop core) and bytes of the signal log.
MAX_TICK_PREVIEW_PRODUCT = 2e10
MAX_LOG_BYTES = 2e9
LOG_CHANNELS_ESTIMATE = 64
