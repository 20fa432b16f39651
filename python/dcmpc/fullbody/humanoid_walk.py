"""One closed-loop walk of a real humanoid (G1, Talos) in MuJoCo: ``walk_humanoid("g1", scenario) -> Result``.

Per 1 ms tick: perfect floating-base estimate + encoders -> Pinocchio -> COM, DCM -> ``_core.Walker.tick``
(pattern, NMPC, delta u, delta T, hip acceleration, CMP, swing feet) -> torque QP (torque_qp.py) ->
joint torques -> ``mj_step``. The walker runs with the robot's derived LIPFM parameters and nominal
gait (robot_parameters.py) unless the scenario overrides them. Its footholds are the centres of the
ZMP regions (sole ∩ ankle-torque bound); the ankle goes to foothold - zmp_centre. Contacts switch
with the walker's phases (support 0: both, 1: left, 2: right). The push acts on the root link
(pelvis) horizontally while the scenario's push lasts.

Tasks built here: COM c'' = omega^2 (c - p_cmp) (the walker's CMP) with a DCM feedback k_dcm on the
walker's DCM error left to the NMPC (0 by default), COM height PD; angular momentum rate from the
hip strategy (L_x' = -J_roll theta''_roll, L_y' = J_pitch theta''_pitch) minus damping; torso to the
flywheel angle (roll about -x, pitch about y); root link (pelvis) upright in roll and pitch and at the
feet's mean heading in yaw (G1; the QP also holds G1's joint ranges); swing foot: PD to the walker's swing-foot point with
its finite-difference velocity/acceleration as feed-forward, sole kept flat.

Turning (a footstep plan with headings): every foot follows the walker's heading (the swing foot
turns from its lift-off heading to the landing one with the walker's smoothstep; the orientation
task of a swing sole is Rz(yaw), a stance sole is held by its contact rows), the ankle is the
foothold minus the ZMP-region centre rotated by the foot's heading, the torso heads the mean of
both feet's headings (continuous through a swing), and the hip strategy's angular momentum rate is
rotated by the walker's stance heading (frame_yaw), as the walker rotates its CMP shift. The CoP
box of a sole needs no rotation: the contact points move with the foot.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Mapping, Optional

import numpy as np

from .. import _core
from ..errors import ScenarioError
from ..result import Result
from ..simulation import resolve
from .debris import Debris, UnevenSupport, humanoid_area, humanoid_blocks
from .stance import initial_stance, make_walker, mean_heading, rot_z, rotate2
from .robot_parameters import SOFT_SWING_ROBOTS, SWING_HEIGHT
from .walk_log import COPY_CHANNELS, TouchdownTracker, lipfm_channels, walk_summary
from .torque_qp import QpTargets, TorqueQp, TorqueQpSettings

SETTLE_TIME = 0.5  # [s] standing (QP, COM to the plan's start) before the walk (not logged)
EXTRA_CHANNELS = ["com_z", "measured_zmp_x", "measured_zmp_y", "foot_force_left", "foot_force_right",
                  "left_sole_x", "left_sole_y", "left_sole_z", "right_sole_x", "right_sole_y", "right_sole_z",
                  "qp_time_us", "mj_step_time_us", "left_sole_yaw", "right_sole_yaw", "torso_yaw",
                  "left_foot_yaw", "right_foot_yaw", "frame_yaw", "pelvis_yaw"]


@dataclass
class WalkGains:
    kp_z: float = 400.0        # [1/s^2] COM height
    kd_z: float = 40.0         # [1/s]
    k_angular: float = 2.0     # [1/s] angular momentum damping
    kp_torso: float = 400.0    # [1/s^2]
    kd_torso: float = 40.0     # [1/s]
    kp_foot: float = 2500.0    # [1/s^2] swing foot position
    kd_foot: float = 100.0     # [1/s]
    # root link (pelvis) upright, roll and pitch (yaw: pelvis_yaw below): without it the hip strategy's torso roll
    # rolled G1's pelvis the other way (measured 0.5-0.7 rad after a 90 N +y push) instead of pushing on
    # the ground. None: the robot's default (PELVIS_KP: G1 on, Talos off) on a straight walk, off on a
    # footstep plan (the G1 turning walk fell with it); 0 switches the task off.
    # Soft on purpose: with kp 400, kd 40 and w_pelvis 1e2 G1's stance sole chattered (2-4 of its 4
    # contact points, ankles at their torque limit) and a 40 N +y push fell; with 100 / 20 / 10 the 40
    # and 70 N pushes were recovered. Talos (no waist roll) fell at the end of the unpushed 8-step walk
    # with the task (max DCM error 0.78 m) and walks without it (12.8 mm)
    kp_pelvis: Optional[float] = None  # [1/s^2]
    kd_pelvis: float = 20.0    # [1/s]
    # the pelvis task's yaw (to the mean heading of the feet) with the same gains, when the task is on:
    # with roll/pitch only, G1's pelvis swung up to +-1 rad in yaw each step even unpushed (the waist yaw
    # and the hip yaws taking it up, the legs twisted to their joint limits late in a pushed walk)
    pelvis_yaw: bool = True
    kp_pelvis_yaw: Optional[float] = None  # [1/s^2] None: kp_pelvis
    kd_pelvis_yaw: Optional[float] = None  # [1/s] None: kd_pelvis
    kp_posture: float = 100.0  # [1/s^2]
    kd_posture: float = 20.0   # [1/s]
    fall_height: float = 0.6   # [-] fall when the root link is below this share of its standing height
    fall_tilt: float = 1.0     # [rad] ... or its z axis tilts more than this from the vertical
    # late touchdown: a foot the walker puts in stance is a stance contact of the QP only once its
    # force sensor carries this share of m g; until then it keeps moving down (0: switch with the
    # walker's phase)
    touchdown_force: float = 0.1   # [-] share of m g
    touchdown_speed: float = 0.3   # [m/s] descent of a foot that has not touched down yet
    # debris: a stance sole touching a block gets the QP's contact points where it touches
    # (debris.UnevenSupport; False: the flat sole's points always)
    uneven_support: bool = True
    # [m^2] a smaller support hull (a sole balanced on a block edge: a line) keeps the flat sole's points
    # (0: never). Measured on the 40-block G1 walks, seeds 1-10 (docs/fullbody.md): with 0, seeds 2 and 10
    # fell late (support hull area 0 over many ticks, failed QP ticks); with 0.002 (a fifth of the sole)
    # they finished but 7 and 9 fell: 8 of 10 either way (the flat points: 8 of 10, seeds 1 and 5 fell)
    uneven_min_area: float = 0.002
    # the swing foot's trajectory: the walker's (a cubic Bezier, paper's released code) lands the foot with
    # 1.5 D / T horizontally and 3 lift_height / T vertically (D the swing travel, T the adapted step
    # duration): measured on G1, a 0.35 m step shortened to 0.4 s hit the floor at 2 m/s forward and
    # 0.9 m/s down, 3.5 m g on the landing sole for 20 ms, and the body bounced off it (both feet unloaded
    # in the next single support). True: SoftSwing below (lands at rest); None: the robot's default
    # (SOFT_SWING: G1 on, Talos off)
    soft_swing: Optional[bool] = None
    soft_swing_height: float = SWING_HEIGHT  # [m] apex above the floor (the walker's Bezier peak: 0.75 x 0.12 m)
    # SoftSwing feeds the moving target's velocity forward (m(s) dP3/dt, each axis clipped to
    # soft_swing_target_speed_max: a faster change is a jump of the target, e.g. the walker's step interval,
    # not a motion to follow); False: the profile's own velocity only (the code before: a ramp lag kd v / kp,
    # 2.8 cm at 0.7 m/s)
    soft_swing_target_velocity: bool = True
    # [m/s] (x, y), default the NMPC's default foot_speed_max (the rate at which it moves delta u), range > 0
    soft_swing_target_speed_max: tuple = tuple(float(x) for x in _core.NmpcLimits().foot_speed_max)


#: the pelvis task's kp [1/s^2] per robot when WalkGains.kp_pelvis is None (0: off)
PELVIS_KP = {"g1": 100.0, "talos": 0.0}
#: the torque QP's joint-limit rows per robot when no qp_settings are given (TorqueQpSettings.joint_limit_horizon,
#: s; 0: off). Talos off: with them its unpushed 8-step walk tracked the ZMP worse (single-support error
#: 31.6 against 24.7 mm RMS, max DCM error 17.7 against 12.8 mm; measured, not analysed)
JOINT_LIMIT_HORIZON = {"g1": 0.05, "talos": 0.0}
#: WalkGains.soft_swing per robot when it is None
SOFT_SWING = {"g1": "g1" in SOFT_SWING_ROBOTS, "talos": "talos" in SOFT_SWING_ROBOTS}


def _min_jerk(s: float):
    """The min-jerk profile m(s) = 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives (0 at s = 0, 1)."""
    return (s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2, 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s))


def _bump(s: float):
    """64 s^3 (1 - s)^3 (peak 1 at s = 0.5, at rest at both ends) and its first two derivatives."""
    u = 1.0 - s
    return (64.0 * s ** 3 * u ** 3, 192.0 * s * s * u * u * (u - s), 384.0 * s * u * (u * u - 3.0 * s * u + s * s))


class SoftSwing:
    """A swing-foot trajectory that lifts off and lands at rest: the ankle point moves from its lift-off
    point P0 to the walker's (adapted) landing point P3 along the min-jerk profile,
    P0 + (P3 - P0) (10 s^3 - 15 s^4 + 6 s^5), and up and down by ``height`` 64 s^3 (1 - s)^3, in a phase s
    that runs from 0 at lift-off to 1 at the walker's last swing tick of the adapted step duration:
    s' = (1 - s) / tau, tau the time left to that tick. With the step duration unchanged s = t / (T - tick),
    the walker's own phase; when the NMPC shortens the step s speeds up instead of jumping (the walker's
    Bezier jumps with s = t / (T - tick)). A moved foothold moves the point by m(s) times the change, as
    the walker's Bezier does (the NMPC's foot_speed_max bounds that rate). The velocity and acceleration
    fed forward are those of the profile at the current phase rate (the rate's own change not included),
    and the velocity also m(s) times the target's own velocity (its change over the last tick, each axis
    clipped to ``target_speed_max``, m/s; default no clip): without that term a target moving at v left
    the PD a ramp error kd v / kp (100 x 0.7 / 2500 = 2.8 cm at the NMPC's foot speed bound; measured on
    G1: every pushed step landed 2.8-3.7 cm behind its target)."""

    def __init__(self, height: float, target_speed_max=(np.inf, np.inf), target_velocity: bool = True) -> None:
        self.height = height
        self.phase = [0.0, 0.0]
        self.start = [None, None]
        self.previous_target = [None, None]
        self.target_speed_max = np.asarray(target_speed_max, float)
        self.target_velocity = target_velocity

    def reset(self, side: int) -> None:
        self.start[side] = None
        self.previous_target[side] = None

    def update(self, side: int, start: np.ndarray, target: np.ndarray, floor_z: float, time_in_phase: float,
               step_duration: float, tick: float):
        """start: the walker's swing point at lift-off (ankle, 3; taken on the first call after a reset);
        target: the landing ankle point (3, z ignored); floor_z: the ankle's height on the floor.
        Returns the tick's (p, v, a)."""
        if self.start[side] is None:
            self.start[side] = np.array(start, float)
            self.phase[side] = 0.0
        tau = step_duration - tick - time_in_phase  # time left to the walker's last swing tick
        s = self.phase[side]
        rate = (1.0 - s) / tau if tau > 0.5 * tick else 0.0
        m, dm, ddm = _min_jerk(s)
        b, db, ddb = _bump(s)
        p0 = self.start[side]
        d = np.array((target[0] - p0[0], target[1] - p0[1]))
        p = np.array((p0[0] + d[0] * m, p0[1] + d[1] * m, floor_z + self.height * b))
        v = np.array((d[0] * dm * rate, d[1] * dm * rate, self.height * db * rate))
        prev = self.previous_target[side]
        if self.target_velocity and prev is not None:  # the moving target's share m(s) dP3/dt
            vt = np.clip((np.asarray(target[:2], float) - prev) / tick, -self.target_speed_max, self.target_speed_max)
            v[:2] += m * vt
        self.previous_target[side] = np.array(target[:2], float)
        a = np.array((d[0] * ddm, d[1] * ddm, self.height * ddb)) * rate * rate
        self.phase[side] = min(1.0, s + rate * tick) if tau > 0.5 * tick else 1.0
        return p, v, a


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def task_targets(h, gk: WalkGains, J, z_com: float, kp_pelvis: float, q, v, c, cd, acc_xy, hip, theta, rate, swing,
                 frame_yaw: float = 0.0, heading: float = 0.0, heading_rate: float = 0.0) -> QpTargets:
    """The torque QP's targets of one tick (the walk and the live mode share them): COM acceleration
    (``acc_xy`` from the CMP, height PD to ``z_com``), the hip strategy's angular momentum rate
    L' = (-J_roll hip_roll, J_pitch hip_pitch, 0) minus a damping of L, the torso at the flywheel
    angle ``theta`` / rate (turning: the hip strategy in the stance axes ``frame_yaw``, the torso at
    ``heading``), the posture PD, the swing feet ``swing``, and the pelvis upright when ``kp_pelvis``
    > 0. Pinocchio's data must hold the tick's kinematics (frame placements)."""
    import pinocchio as pin

    pm, pd = h.pin_model, h.pin_data
    pin.computeCentroidalMomentum(pm, pd, q, v)
    L = pd.hg.angular
    acc = np.array((acc_xy[0], acc_xy[1], gk.kp_z * (z_com - c[2]) - gk.kd_z * cd[2]))
    Ldot = np.array([-J[0] * hip[0], J[1] * hip[1], 0.0])
    R_des = _rot_x(-theta[0]) @ _rot_y(theta[1])
    w_des = np.array([-rate[0], rate[1], 0.0])
    a_ff = np.array([-hip[0], hip[1], 0.0])
    if frame_yaw != 0.0 or heading != 0.0:  # turning: the hip strategy in the stance axes, the torso heading
        Ldot = rot_z(frame_yaw) @ Ldot
        Rz = rot_z(heading)
        R_des = Rz @ R_des
        w_des = Rz @ w_des + (0.0, 0.0, heading_rate)
        a_ff = Rz @ a_ff
    Ldot = Ldot - gk.k_angular * L
    Rt = pd.oMf[h.torso_frame].rotation
    wt = pin.getFrameVelocity(pm, pd, h.torso_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).angular
    torso = a_ff + gk.kp_torso * pin.log3(R_des @ Rt.T) + gk.kd_torso * (w_des - wt)
    post = gk.kp_posture * (h.q_posture - q[7:]) - gk.kd_posture * v[6:]
    pelvis = None
    if kp_pelvis:
        Rr = pd.oMf[h.root_frame].rotation
        wr = pin.getFrameVelocity(pm, pd, h.root_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).angular
        tilt = np.cross(Rr[:, 2], (0.0, 0.0, 1.0))  # axis x sin(angle) that brings the root z axis up
        pelvis = kp_pelvis * tilt[:2] - gk.kd_pelvis * wr[:2]
        if gk.pelvis_yaw:  # yaw to the feet's mean heading (the root's x axis projected on the floor)
            e = heading - np.arctan2(Rr[1, 0], Rr[0, 0])
            e = np.arctan2(np.sin(e), np.cos(e))
            kp_y = kp_pelvis if gk.kp_pelvis_yaw is None else gk.kp_pelvis_yaw
            kd_y = gk.kd_pelvis if gk.kd_pelvis_yaw is None else gk.kd_pelvis_yaw
            pelvis = np.append(pelvis, kp_y * e + kd_y * (heading_rate - wr[2]))
    return QpTargets(com_accel=acc, angular_momentum_rate=Ldot, torso_angular_accel=torso,
                     posture_accel=post, swing_accel=swing, pelvis_angular_accel=pelvis)


def swing_foot_accel(h, gk: WalkGains, side: int, p, vel, accff, late: bool, foot_yaw: float, yaw_rate: float,
                     yaw_accel: float, tick: float) -> np.ndarray:
    """The swing sole's acceleration target (6: linear, angular; world) of one tick (the walk and the
    live mode share it): feed-forward ``accff`` plus a PD to the ankle point ``p`` / velocity ``vel``;
    the sole flat, at the walker's heading ``foot_yaw`` with its rate and acceleration fed forward.
    ``late``: the walker has the foot down but the sensor has not (late touchdown): down at
    touchdown_speed at the landing point. Pinocchio's data must hold the tick's frame placements."""
    import pinocchio as pin

    pm, pd = h.pin_model, h.pin_data
    fid = h.foot_frames[side]
    if late:
        cur = pd.oMf[fid].translation
        p = np.array((p[0], p[1], cur[2] - gk.touchdown_speed * tick))
        vel, accff = np.array((0.0, 0.0, -gk.touchdown_speed)), np.zeros(3)
    vf = pin.getFrameVelocity(pm, pd, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    lin = np.clip(accff, -50, 50) + gk.kp_foot * (p - pd.oMf[fid].translation) + gk.kd_foot * (vel - vf.linear)
    if foot_yaw == 0.0:
        ang = -gk.kp_torso * pin.log3(pd.oMf[fid].rotation) - gk.kd_torso * vf.angular  # sole flat
    else:  # sole flat at the walker's heading of this foot, its yaw rate/acceleration fed forward
        Rf = rot_z(foot_yaw)
        w_ff = np.array((0.0, 0.0, yaw_rate))
        ang = (np.array((0.0, 0.0, np.clip(yaw_accel, -200.0, 200.0)))
               + gk.kp_torso * pin.log3(Rf @ pd.oMf[fid].rotation.T) + gk.kd_torso * (w_ff - vf.angular))
    return np.concatenate((lin, ang))


def foot_forces(h, out: np.ndarray) -> np.ndarray:
    """Per foot (the foot force sensors): vertical force [N] and its moments fz*x, fz*y; out (2, 3)."""
    import mujoco

    m, d = h.model, h.data
    out[:] = 0.0
    if d.ncon == 0:
        return out
    con = d.contact  # the arrays of all active contacts at once
    b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
    body = np.where(b1 == 0, b2, np.where(b2 == 0, b1, -1))
    idx = np.flatnonzero((body == h.foot_bodies[0]) | (body == h.foot_bodies[1]))
    if idx.size == 0:
        return out
    f6 = np.zeros((idx.size, 6))
    for j, i in enumerate(idx.tolist()):
        mujoco.mj_contactForce(m, d, i, f6[j])
    fr = con.frame[idx]
    fz = np.abs(f6[:, 0] * fr[:, 2] + f6[:, 1] * fr[:, 5] + f6[:, 2] * fr[:, 8])  # world z of the contact force
    pos = con.pos[idx]
    for k, foot in enumerate(h.foot_bodies):
        sel = body[idx] == foot
        out[k] = (fz[sel].sum(), fz[sel] @ pos[sel, 0], fz[sel] @ pos[sel, 1])
    return out


def walk_humanoid(robot: str = "g1", scenario=None, overrides: Optional[Mapping[str, Any]] = None,
                  gains: Optional[WalkGains] = None, qp_settings: Optional[TorqueQpSettings] = None,
                  debris: Optional[Debris] = None, frame_callback: Optional[Callable[..., None]] = None,
                  frame_every: int = 33) -> Result:
    """One walk of humanoid ``robot`` under the whole-body torque QP (see the module docstring).

    ``debris``: seeded blocks on the robot's path (:mod:`dcmpc.fullbody.debris`; default none).
    ``frame_callback(humanoid, t, push)`` is called every ``frame_every`` ticks after the physics
    step (video rendering, :mod:`dcmpc.fullbody.video`).

    The walk runs with every BLAS and OpenMP pool of the process on one thread (threadpoolctl;
    numpy's and scipy's OpenBLAS, libgomp): with several threads their reductions are not bitwise
    reproducible, and a walk near the edge of a fall then recovers or falls from run to run
    (measured: the same 90 N push on G1 did both)."""
    import mujoco  # noqa: F401 (loaded before the limit, so that their thread pools are limited too)
    import pinocchio  # noqa: F401
    import proxsuite  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _walk_humanoid(robot, scenario, overrides, gains, qp_settings, debris, frame_callback, frame_every)


def _walk_humanoid(robot: str, scenario, overrides: Optional[Mapping[str, Any]], gains: Optional[WalkGains],
                   qp_settings: Optional[TorqueQpSettings], debris: Optional[Debris] = None,
                   frame_callback: Optional[Callable[..., None]] = None, frame_every: int = 33) -> Result:
    import mujoco
    import pinocchio as pin

    from .humanoid_model import Humanoid
    from .robot_parameters import robot_parameters

    gk = gains or WalkGains()
    params = robot_parameters(robot)
    sc = resolve(scenario, {**params.overrides(), **(overrides or {})})
    core = sc.core_parameters()
    controller = sc.build_controller(core)
    walker = make_walker(core, controller)  # the straight walk of [gait] or the footstep plan (turning)
    # the pelvis task: the robot's default on a straight walk, off on a footstep plan (measured: with it
    # the G1 turning walk of tests/python/test_humanoid_walk.py fell; an explicit kp_pelvis wins)
    kp_pelvis = gk.kp_pelvis if gk.kp_pelvis is not None else (PELVIS_KP.get(robot, 0.0) if core.plan is None else 0.0)
    try:
        dist = _core.Disturbance(core.pushes, core.settings.tick)
    except ValueError as exc:
        raise ScenarioError.from_message(str(exc)) from exc
    debris = debris or Debris()
    debris.validate()
    blocks = None
    if debris.count:  # on the robot's path: the plan's nominal footholds (ZMP-region centres)
        l0_, _, r0_, _, _ = initial_stance(core)
        sole_x = (params.sole_x[0] - params.zmp_centre[0], params.sole_x[1] - params.zmp_centre[0])
        xr, yr = humanoid_area((l0_, r0_), walker.nominal_footholds(), sole_x, 0.5 * core.robot.pelvis_width)
        blocks = humanoid_blocks(debris, xr, yr)
    h = Humanoid(robot, debris_xml=blocks)
    m, d = h.model, h.data
    tick = core.settings.tick
    m.opt.timestep = tick
    omega = core.robot.omega()
    J = (core.robot.inertia_roll, core.robot.inertia_pitch)
    pm, pd = h.pin_model, h.pin_data
    centre = np.array([params.zmp_centre[0], params.zmp_centre[1], 0.0])
    centre_of = (centre, centre * (1, -1, 1))  # right foot mirrored in y (in the foot's axes)
    ankle_height = -float(np.mean(h.sole_points[0][:, 2]))

    # initial pose: foothold centres at the plan's initial feet, feet flat, then settle under the QP
    l0, lyaw0, r0, ryaw0, (ox, oy) = initial_stance(core)
    yaw0 = mean_heading(lyaw0, ryaw0)
    # the ankles' midpoint: each foothold minus its ZMP-region centre in the foot's axes
    mid0 = 0.5 * ((l0 - rotate2(centre_of[0][:2], lyaw0)) + (r0 - rotate2(centre_of[1][:2], ryaw0)))
    if core.plan is None:  # the straight walk: exactly as before plans (feet symmetric about the origin)
        mid0 = np.array((ox - centre[0], oy))
    q0 = h.standing_configuration(mid0[0], mid0[1], yaw0)
    h.set_mujoco_state(q0)
    mujoco.mj_forward(m, d)
    if qp_settings is None:
        qp_settings = TorqueQpSettings(joint_limit_horizon=JOINT_LIMIT_HORIZON.get(robot, 0.05))
    qp = TorqueQp(h, qp_settings)
    uneven = UnevenSupport(h, gk.uneven_min_area) if debris.count and gk.uneven_support else None
    z_com = pin.centerOfMass(pm, pd, q0)[2]
    c_start = np.array([ox, oy, z_com])
    root = m.body(h.spec.root).id

    def targets_for(q, v, c, cd, acc_xy, hip, theta, rate, swing, frame_yaw=0.0, heading=0.0, heading_rate=0.0):
        return task_targets(h, gk, J, z_com, kp_pelvis, q, v, c, cd, acc_xy, hip, theta, rate, swing,
                            frame_yaw, heading, heading_rate)

    zero2 = np.zeros(2)
    for _ in range(int(round(SETTLE_TIME / tick))):
        q, v = h.pin_state()
        c = pin.centerOfMass(pm, pd, q, v)
        cd = pd.vcom[0].copy()
        pin.framesForwardKinematics(pm, pd, q)
        acc_xy = 100.0 * (c_start[:2] - c[:2]) - 20.0 * cd[:2]
        tau, _, _, _ = qp.solve(q, v, (True, True), targets_for(q, v, c, cd, acc_xy, zero2, zero2, zero2,
                                                                (None, None)))
        h.apply_torques(tau)
        mujoco.mj_step(m, d)

    names = list(_core.Walker.target_names)
    ix = {n: i for i, n in enumerate(names)}
    out = np.zeros(len(names))
    channels = lipfm_channels() + EXTRA_CHANNELS
    ch = {n: i for i, n in enumerate(channels)}
    log = np.full((walker.max_ticks, len(channels)), np.nan)
    copy_dst = np.array([ch[n] for n in COPY_CHANNELS])
    copy_src = np.array([ix[n] for n in COPY_CHANNELS])
    theta, rate = np.zeros(2), np.zeros(2)
    forces = np.zeros((2, 3))
    foot_forces(h, forces)
    landed = [True, True]  # both feet stand after the settling
    mg = h.mass * 9.81
    foot_prev = [None, None]
    foot_vel = [np.zeros(3), np.zeros(3)]
    soft = gk.soft_swing if gk.soft_swing is not None else SOFT_SWING.get(robot, False)
    soft_swing = SoftSwing(gk.soft_swing_height, gk.soft_swing_target_speed_max, bool(gk.soft_swing_target_velocity)) if soft else None
    touchdowns = TouchdownTracker()
    heading_prev = yaw0
    yaw_prev, yaw_rate, yaw_accel = [lyaw0, ryaw0], [0.0, 0.0], [0.0, 0.0]
    zmp_err_ss = []
    fell, fall_time, fall_reason = False, None, None
    max_err, zmp_out, cmp_out, first_cmp_out = 0.0, 0, 0, None
    rows, qp_fail, qp_soft = 0, 0, 0
    qp_time = mj_time = 0.0
    z_root0 = d.qpos[2]
    start, start_cpu = time.perf_counter(), time.process_time()
    for k in range(walker.max_ticks):
        q, v = h.pin_state()
        c = pin.centerOfMass(pm, pd, q, v)
        cd = pd.vcom[0].copy()
        dcm = c[:2] + cd[:2] / omega
        walker.hold_standing(dist.acting())
        if not walker.tick(dcm, theta, rate, out):
            break
        t, phase, tis = out[ix["t"]], int(out[ix["phase"]]), out[ix["time_in_phase"]]
        push = dist.force(t, walker.push_phase(phase), tis)  # the step numbering of pushes
        support = int(out[ix["support"]])
        walker_stance = (support != 2, support != 1)
        # late touchdown (foot force sensors, last tick): a foot the walker lands stays a swing foot
        # of the QP, moving down, until it carries load
        for side in (0, 1):
            if not walker_stance[side]:
                landed[side] = False
            elif not landed[side] and (gk.touchdown_force <= 0.0 or forces[side, 0] >= gk.touchdown_force * mg):
                landed[side] = True
        stance = (walker_stance[0] and landed[0], walker_stance[1] and landed[1])
        hip = np.array((out[ix["hip_accel_roll"]], out[ix["hip_accel_pitch"]]))
        rate += hip * tick
        theta += rate * tick
        cmp = np.array((out[ix["cmp_x"]], out[ix["cmp_y"]]))
        foot_yaw = (float(out[ix["left_foot_yaw"]]), float(out[ix["right_foot_yaw"]]))
        frame_yaw = float(out[ix["frame_yaw"]])
        heading = mean_heading(*foot_yaw)
        heading_rate = np.arctan2(np.sin(heading - heading_prev), np.cos(heading - heading_prev)) / tick
        heading_prev = heading
        for side in (0, 1):  # the feet's commanded yaw rate and acceleration (finite differences)
            w = np.arctan2(np.sin(foot_yaw[side] - yaw_prev[side]), np.cos(foot_yaw[side] - yaw_prev[side])) / tick
            yaw_accel[side] = (w - yaw_rate[side]) / tick
            yaw_rate[side] = w
            yaw_prev[side] = foot_yaw[side]
        pin.framesForwardKinematics(pm, pd, q)
        # touchdown: the landed sole centre and heading against the walker's target of the last swing tick
        sole_centres = [pd.oMf[f].act(cs) for f, cs in zip(h.foot_frames, centre_of)]
        sole_yaws = [float(np.arctan2(pd.oMf[f].rotation[1, 0], pd.oMf[f].rotation[0, 0])) for f in h.foot_frames]
        touchdowns.update(support, out[[ix["swing_target_x"], ix["swing_target_y"]]], foot_yaw, sole_centres, sole_yaws)
        swing = [None, None]
        for side, key in ((0, "left_foot"), (1, "right_foot")):
            p = np.array((out[ix[key + "_x"]], out[ix[key + "_y"]], out[ix[key + "_z"]]))
            p -= centre_of[side] if foot_yaw[side] == 0.0 else rot_z(foot_yaw[side]) @ centre_of[side]
            p[2] = out[ix[key + "_z"]] + ankle_height
            if foot_prev[side] is None:
                foot_prev[side] = p.copy()
            vel = (p - foot_prev[side]) / tick
            accff = (vel - foot_vel[side]) / tick
            foot_vel[side], foot_prev[side] = vel, p.copy()
            if soft_swing is not None:
                if walker_stance[side]:
                    soft_swing.reset(side)
                else:  # the landing ankle point: the walker's adapted foothold minus the ZMP-region centre
                    tgt = np.array((out[ix["swing_target_x"]], out[ix["swing_target_y"]], 0.0))
                    tgt -= centre_of[side] if foot_yaw[side] == 0.0 else rot_z(foot_yaw[side]) @ centre_of[side]
                    p, vel, accff = soft_swing.update(side, p, tgt, ankle_height, tis, out[ix["step_duration"]],
                                                      tick)
            if not stance[side]:
                swing[side] = swing_foot_accel(h, gk, side, p, vel, accff, walker_stance[side], foot_yaw[side],
                                               yaw_rate[side], yaw_accel[side], tick)
        acc_xy = omega ** 2 * (c[:2] - cmp)
        if uneven is not None:  # a stance sole on a block: the QP's contact points where it touches
            uneven.update(stance)
        t0 = time.perf_counter()
        tau, _, _, ok = qp.solve(q, v, stance, targets_for(q, v, c, cd, acc_xy, hip, theta, rate, swing,
                                                           frame_yaw, heading, heading_rate))
        t1 = time.perf_counter()
        qp_fail += int(not ok)
        qp_soft += int(qp.status == "soft")
        h.apply_torques(tau)
        d.xfrc_applied[root, :] = 0.0
        d.xfrc_applied[root, :2] = push
        foot_forces(h, forces)
        fz = forces[:, 0].sum()
        zmp_meas = (forces[:, 1].sum() / fz, forces[:, 2].sum() / fz) if fz > 1.0 else (np.nan, np.nan)
        zmp_cmd = out[[ix["zmp_x"], ix["zmp_y"]]]
        if support != 0 and fz > 1.0:
            zmp_err_ss.append(float(np.hypot(zmp_meas[0] - zmp_cmd[0], zmp_meas[1] - zmp_cmd[1])))
        r = log[rows]
        r[copy_dst] = out[copy_src]  # the walker's channels, one gather
        step = walker.push_phase(phase)  # the step numbering (an intermediate double support: the next step's)
        r[ch["step"]] = (step if step >= 0 else walker.push_phase(phase + 1)) - 1
        r[ch["push_force_x"]], r[ch["push_force_y"]] = push[0], push[1]
        r[ch["com_x"]], r[ch["com_y"]], r[ch["com_z"]] = c
        r[ch["com_velocity_x"]], r[ch["com_velocity_y"]] = cd[0], cd[1]
        r[ch["zmp_ref_x"]], r[ch["zmp_ref_y"]] = out[ix["support_foothold_x"]], out[ix["support_foothold_y"]]
        r[ch["torso_roll"]], r[ch["torso_pitch"]] = theta
        r[ch["torso_rate_roll"]], r[ch["torso_rate_pitch"]] = rate
        r[ch["measured_zmp_x"]], r[ch["measured_zmp_y"]] = zmp_meas
        r[ch["foot_force_left"]], r[ch["foot_force_right"]] = forces[0, 0], forces[1, 0]
        for side, name in ((0, "left"), (1, "right")):
            sc_ = sole_centres[side]
            r[ch[f"{name}_sole_x"]], r[ch[f"{name}_sole_y"]] = sc_[0], sc_[1]
            r[ch[f"{name}_sole_z"]] = sc_[2]
            r[ch[f"{name}_sole_yaw"]] = sole_yaws[side]
            r[ch[f"{name}_foot_yaw"]] = foot_yaw[side]
        Rt = pd.oMf[h.torso_frame].rotation
        r[ch["torso_yaw"]] = float(np.arctan2(Rt[1, 0], Rt[0, 0]))
        Rr = pd.oMf[h.root_frame].rotation
        r[ch["pelvis_yaw"]] = float(np.arctan2(Rr[1, 0], Rr[0, 0]))
        r[ch["frame_yaw"]] = frame_yaw
        r[ch["qp_time_us"]] = 1e6 * (t1 - t0)
        rows += 1
        max_err = max(max_err, float(np.hypot(out[ix["dcm_error_x"]], out[ix["dcm_error_y"]])))
        zmp_out += int(out[ix["zmp_outside_support"]])
        if out[ix["cmp_outside_support"]]:
            cmp_out += 1
            first_cmp_out = t if first_cmp_out is None else first_cmp_out
        t2 = time.perf_counter()
        mujoco.mj_step(m, d)
        t3 = time.perf_counter()
        if frame_callback is not None and k % frame_every == 0:
            frame_callback(h, t, push)
        r[ch["mj_step_time_us"]] = 1e6 * (t3 - t2)
        qp_time += t1 - t0
        mj_time += t3 - t2
        reason = None
        if d.qpos[2] < gk.fall_height * z_root0:
            reason = "root link below %.0f %% of its standing height" % (100 * gk.fall_height)
        elif d.xmat[root][8] < np.cos(gk.fall_tilt):  # R_zz = cos(tilt of the body z axis)
            reason = "root link tilted more than %.2f rad" % gk.fall_tilt
        else:
            body = h.non_foot_ground_contact()
            if body is not None:
                reason = f"{body} touched the ground"
        if reason is None and not np.all(np.isfinite(d.qpos)):
            reason = "non-finite state"
        if reason is not None:
            fell, fall_time, fall_reason = True, float(t + tick), reason
            break
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    sim_time = rows * tick
    summary = walk_summary(
        walker, dist, log, rows, fell=fell, fall_time=fall_time, fall_reason=fall_reason, max_dcm_error=max_err,
        zmp_outside_ticks=zmp_out, cmp_outside_ticks=cmp_out, first_cmp_outside_time=first_cmp_out,
        plant="mujoco whole body (torque QP)", model=robot, qp_failures=qp_fail, qp_soft_ticks=qp_soft,
        debris_count=debris.count, debris_seed=debris.seed, debris_height_m=debris.height,
        max_foot_force_N=float(np.nanmax(log[:rows, [ch["foot_force_left"], ch["foot_force_right"]]])) if rows else None,
        **touchdowns.summary(),
        zmp_error_single_support_rms_m=float(np.sqrt(np.mean(np.square(zmp_err_ss)))) if zmp_err_ss else None,
        real_time_factor=sim_time / wall if wall > 0 else None,
        real_time_factor_cpu=sim_time / cpu if cpu > 0 else None,
        qp_to_mj_step_cost=qp_time / mj_time if mj_time > 0 else None,
        loop_to_mj_step_cost=wall / mj_time if mj_time > 0 else None)
    return Result(sc, controller.name, log[:rows].copy(), channels, walker.footholds(), walker.nominal_footholds(),
                  walker.nominal_phase_start_times(), summary, wall)
