"""LIPFM parameters derived from a humanoid model: ``robot_parameters("g1")``.

Everything is computed from the package's URDF in the walking posture (both soles flat on z = 0):

| field                | unit     | how                                                                          |
|----------------------|----------|------------------------------------------------------------------------------|
| mass                 | kg       | sum of the link masses                                                       |
| com_height           | m        | COM height above the soles in the walking posture                            |
| inertia_pitch/roll   | kg m^2   | centroidal angular momentum per unit waist joint rate, |A_g[ang, waist dof]| (the upper body as the flywheel; 0 without such a joint: that strategy is off) |
| sole_x, sole_y       | m        | sole contact points' rectangle in the foot frame, relative to the ankle (inscribed in their hull) |
| ankle_zmp_x, _y      | m        | largest CoP offset the ankle torque holds in single support: tau_max / (m g)  |
| zmp_x, zmp_y         | m        | sole ∩ ankle bound: the ZMP region relative to the ankle (asymmetric)         |
| foot_length, _width  | m        | extent of that region: the LIPFM's foot (symmetric about its centre)          |
| zmp_centre           | m        | centre of that region relative to the ankle (left foot; y mirrored on the right) |
| pelvis_width         | m        | lateral distance of the two region centres in the posture                     |
| min_foot_distance    | m        | sole width (lateral extent of the contact spheres, radius included) + ``FOOT_CLEARANCE``: the landing foothold stays that far from the stance one on the swing side (the NMPC's delta u bound; the soles do not overlap, the legs do not cross) |
| foot_speed_max       | m/s      | the largest swing-foot speed along x / y with the leg's joint speed limits (the unique joint rates of the 6-DoF leg moving the foot without rotation) |
| step_change_hold_time | s       | 0 for both (off); ``landing_window`` gives what it would be for a robot in ``HOLD_ROBOTS``: the time the SoftSwing foot spends within ``LANDING_CLEARANCE`` of the floor at the end of the shortest step (nominal duration + the NMPC's step_time_change_min). Off because the NMPC does not model the hold: with G1's 0.056 s the LIPFM's forward max push fell 9-30 % (docs/fullbody.md) |
| torso limits         | rad, ... | ``TORSO_RANGE_SHARE`` of the waist joint range about the posture; joint speed limit; (tau_max - the gravity torque of the upper body at that angle) / inertia |

The NMPC takes a symmetric foot about the foothold; the asymmetric bounds are kept exactly by
making the foothold the centre of the ZMP region: the whole-body layer puts the ankle at
``foothold - R zmp_centre``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Dict, Tuple

import numpy as np

from .. import _core

GRAVITY = 9.81  # [m/s^2]
#: lateral gap kept between the two soles' edges (swing-foot tracking error, ankle roll) [m]
FOOT_CLEARANCE = 0.02
#: share of the waist joint range (about the walking posture) the LIPFM flywheel may use [-]. With the
#: whole range (1.0) a lateral push on G1 drove the torso roll to the joint stop (0.52 rad), where the
#: upper body's weight shifts the COM 3 cm sideways and takes 10 of the waist's 35 N m; measured with
#: the full-body walk: 70 N +y at the 2nd step fell with 1.0 and was recovered with 0.5
TORSO_RANGE_SHARE = 0.5
#: the swing foot's apex above the floor in ``humanoid_walk.SoftSwing`` (the walker's Bezier peak 0.75 x 0.12) [m]
SWING_HEIGHT = 0.09
#: below this height above the floor the landing swing foot no longer moves sideways freely (its sole
#: spheres touch the floor first on a tilted sole; 1 cm = twice the contact spheres' 5 mm radius) [m]
LANDING_CLEARANCE = 0.01
#: robots whose whole-body walk lands the swing foot at rest (humanoid_walk.SOFT_SWING)
SOFT_SWING_ROBOTS = ("g1",)
#: robots that get the walker's step_change_hold_time = landing_window(shortest step); none: the NMPC does not
#: model the hold (it plans later foothold moves that are then not applied), and with G1's 0.056 s the LIPFM's
#: forward max push at the 2nd step of the 6-step walk fell from 450 / 560 / 570 N to 410 / 440 / 400 N
#: (t = 0 / 0.2 / 0.4 s) while the full body's 390 N forward walk at t = 0 still fell
HOLD_ROBOTS: tuple = ()


def landing_window(step_duration: float, tick: float = 0.001) -> float:
    """[s] the time the SoftSwing foot (lift SWING_HEIGHT 64 s^3 (1 - s)^3) is below LANDING_CLEARANCE at the
    end of a swing of ``step_duration``: (1 - s*) (T - tick), s* > 0.5 where the lift equals the clearance."""
    r = LANDING_CLEARANCE / SWING_HEIGHT  # 64 (s (1 - s))^3 = r
    x = (r / 64.0) ** (1.0 / 3.0)          # s (1 - s)
    s_star = 0.5 * (1.0 + np.sqrt(1.0 - 4.0 * x))
    return float((1.0 - s_star) * (step_duration - tick))


@dataclass
class HumanoidLipfm:
    robot: str
    mass: float
    com_height: float
    inertia_roll: float
    inertia_pitch: float
    sole_x: Tuple[float, float]
    sole_y: Tuple[float, float]
    ankle_zmp_x: float
    ankle_zmp_y: float
    zmp_x: Tuple[float, float]
    zmp_y: Tuple[float, float]
    foot_length: float
    foot_width: float
    zmp_centre: Tuple[float, float]
    pelvis_width: float
    min_foot_distance: float
    step_change_hold_time: float
    foot_speed_max: Tuple[float, float]
    torso_angle_min: Tuple[float, float]
    torso_angle_max: Tuple[float, float]
    torso_velocity_max: Tuple[float, float]
    torso_accel_max: Tuple[float, float]
    lateral_hip_strategy: bool
    step_length: float
    step_width: float
    step_duration: float

    def as_dict(self) -> Dict[str, Any]:
        return asdict(self)

    def overrides(self) -> Dict[str, Any]:
        """Scenario overrides (dotted keys) that give the LIPFM walk these parameters and the nominal gait."""
        return {"robot.mass": self.mass, "robot.com_height": self.com_height, "robot.gravity": GRAVITY,
                "robot.inertia_roll": self.inertia_roll, "robot.inertia_pitch": self.inertia_pitch,
                "robot.foot_length": self.foot_length, "robot.foot_width": self.foot_width,
                "robot.pelvis_width": self.pelvis_width, "robot.min_foot_distance": self.min_foot_distance,
                "robot.step_change_hold_time": self.step_change_hold_time,
                "robot.torso.angle_min": list(self.torso_angle_min), "robot.torso.angle_max": list(self.torso_angle_max),
                "robot.torso.velocity_max": list(self.torso_velocity_max),
                "robot.torso.accel_max": list(self.torso_accel_max),
                "gait.step_length": self.step_length, "gait.step_width": self.step_width,
                "gait.step_duration": self.step_duration}


def _flywheel(h, q, joint) -> float:
    """|dL/dqdot| of the centroidal angular momentum for one joint (axis x for roll, y for pitch)."""
    import pinocchio as pin

    if joint is None:
        return 0.0
    Ag = pin.computeCentroidalMap(h.pin_model, h.pin_data, q)
    col = Ag[3:, h.dof_index[joint]]
    return float(np.max(np.abs(col[:2])))


def _foot_speed(h, q, side: int) -> Tuple[float, float]:
    """Largest foot speed along x and y (m/s) with the leg joints within their speed limits."""
    import pinocchio as pin

    pm, pd = h.pin_model, h.pin_data
    pin.computeJointJacobians(pm, pd, q)
    pin.framesForwardKinematics(pm, pd, q)
    J = pin.getFrameJacobian(pm, pd, h.foot_frames[side], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    fid = h.foot_frames[side]
    # the leg: the joints between the root and the foot
    joint = pm.frames[fid].parentJoint
    chain = []
    while joint > 1:
        chain.append(pm.joints[joint].idx_v)
        joint = pm.parents[joint]
    chain = chain[::-1]
    Jl = J[:, chain]
    vmax = h.v_max[np.array(chain) - 6]
    out = []
    for axis in (0, 1):
        target = np.zeros(6)
        target[axis] = 1.0
        rate = np.linalg.lstsq(Jl, target, rcond=None)[0]  # joint rates per 1 m/s of foot speed
        out.append(float(np.min(vmax / np.maximum(np.abs(rate), 1e-12))))
    return out[0], out[1]


def robot_parameters(name: str) -> HumanoidLipfm:
    """The LIPFM parameters and the nominal gait of humanoid ``name`` ("g1", "talos")."""
    import pinocchio as pin

    from .humanoid_model import Humanoid
    from .humanoids import SOLE_SPHERE_RADIUS

    h = Humanoid(name)
    s = h.spec
    pm, pd = h.pin_model, h.pin_data
    q = h.standing_configuration()
    com = pin.centerOfMass(pm, pd, q)
    pin.framesForwardKinematics(pm, pd, q)
    mg = h.mass * GRAVITY
    pts = h.sole_points[0]  # left foot, foot frame, relative to the ankle (the foot link's origin)
    xs, ys = pts[:, 0], pts[:, 1]
    sole_x = (float(xs.min()), float(xs.max()))
    sole_y = (float(ys[ys < 0].max()), float(ys[ys > 0].min()))  # inscribed in the hull of the points
    tau = dict(zip(h.pin_joint_names, h.tau_max))
    ankle_x = float(tau[s.ankle_pitch[0]] / mg)  # tau = m g d in single support (static, foot mass neglected)
    ankle_y = float(tau[s.ankle_roll[0]] / mg)
    zmp_x = (max(sole_x[0], -ankle_x), min(sole_x[1], ankle_x))
    zmp_y = (max(sole_y[0], -ankle_y), min(sole_y[1], ankle_y))
    centre = (0.5 * (zmp_x[0] + zmp_x[1]), 0.5 * (zmp_y[0] + zmp_y[1]))
    yl = pd.oMf[h.foot_frames[0]].translation[1] + centre[1]
    yr = pd.oMf[h.foot_frames[1]].translation[1] - centre[1]
    inertia = (_flywheel(h, q, s.waist_roll), _flywheel(h, q, s.waist_pitch))
    lo, hi, vel, acc = [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0]
    post = dict(zip(h.pin_joint_names, h.q_posture))
    for k, joint in enumerate((s.waist_roll, s.waist_pitch)):
        if joint is None or inertia[k] <= 0.0:
            continue
        i = h.pin_joint_names.index(joint)
        lo[k] = TORSO_RANGE_SHARE * float(max(-np.pi / 2, min(0.0, h.q_lower[i] - post[joint])))
        hi[k] = TORSO_RANGE_SHARE * float(min(np.pi / 2, max(0.0, h.q_upper[i] - post[joint])))
        vel[k] = float(min(100.0, h.v_max[i]))
        # the torque left after holding the upper body against gravity at either end of the range
        hold = 0.0
        for end in (lo[k], hi[k]):
            qe = q.copy()
            qe[7 + i] += end
            hold = max(hold, abs(float(pin.computeGeneralizedGravity(pm, pd, qe)[h.dof_index[joint]])))
        acc[k] = float(min(1000.0, max(0.0, h.tau_max[i] - hold) / inertia[k]))
    return HumanoidLipfm(
        robot=name, mass=h.mass, com_height=float(com[2]), inertia_roll=inertia[0], inertia_pitch=inertia[1],
        sole_x=sole_x, sole_y=sole_y, ankle_zmp_x=ankle_x, ankle_zmp_y=ankle_y, zmp_x=zmp_x, zmp_y=zmp_y,
        foot_length=zmp_x[1] - zmp_x[0], foot_width=zmp_y[1] - zmp_y[0], zmp_centre=centre,
        pelvis_width=float(yl - yr),
        min_foot_distance=float(ys.max() - ys.min() + 2.0 * SOLE_SPHERE_RADIUS + FOOT_CLEARANCE),
        step_change_hold_time=(landing_window(s.step_duration + _core.NmpcLimits().step_time_change_min)
                               if name in HOLD_ROBOTS else 0.0),
        foot_speed_max=_foot_speed(h, q, 0),
        torso_angle_min=tuple(lo), torso_angle_max=tuple(hi), torso_velocity_max=tuple(vel),
        torso_accel_max=tuple(acc), lateral_hip_strategy=inertia[0] > 0.0,
        step_length=s.step_length, step_width=float(yl - yr), step_duration=s.step_duration)
