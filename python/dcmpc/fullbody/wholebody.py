"""Whole-body layer: walker targets -> joint position targets of the MuJoCo biped, every tick.

* COM: a desired COM (c_d, v_d) follows the LIPM under the walker's CMP command,
  c_d'' = omega^2 (c_d - CMP), and is pulled toward the measured COM/velocity with the
  observer rates ``com_blend``/``velocity_blend`` (1/s); the pelvis is placed so that the
  COM lands on c_d (pelvis target = c_d + measured pelvis-COM offset). With stiff joint servos
  the COM acceleration, hence the ZMP/CMP, follows the command (the ankle torques that result
  realise the ZMP).
* ZMP (single support): ankle damping control (Kajita et al. 2010): the stance ankle's
  pitch/roll servo targets get an offset dq, dq' = (tau_d - tau)/D - dq/T, with the desired
  ankle torque tau_d = the commanded ZMP's moment about the ankle (commanded ZMP - ankle) x F_z
  and tau the measured servo torque, so the centre of pressure follows the command.
* Torso: the waist (pitch/roll) tracks theta integrated from the walker's applied hip
  acceleration (the flywheel of the LIPFM); the walker receives this (theta, theta').
* Pelvis posture: the pelvis orientation used in the IK integrates the measured pelvis roll/pitch
  (times -``posture_gain``), so the ankle offsets do not leave the whole robot leaning.
* COM-ZMP stabiliser (stabilise()): the measured centre of pressure minus the commanded ZMP,
  low-passed, and its integral shift the CMP the desired COM is integrated under (a ZMP running
  ahead accelerates the COM forward); removes the lag of the robot behind the pattern.
* Feet: the walker's swing curve to the adapted foothold, landing at the adapted touchdown time,
  or with ``soft_landing`` a minimum-jerk path to the same target landing at zero velocity
  (swing()); flat, each foot at the walker's heading (left/right_foot_yaw: the swing foot turns
  from its lift-off heading to the landing foot's with the walker's smoothstep); analytic leg IK
  (ik.py) for both legs.
* Turning: the pelvis heading follows the feet (the mean of both feet's headings, continuous
  through the swing); the ankle damping control maps the ZMP error into the stance foot's own
  axes (its commanded heading, set_foot_yaw()), so the ZMP box is the rotated sole; the COM-ZMP stabiliser and
  the desired COM are in world axes (rotation-free). The torso flywheel's roll/pitch act in the
  pelvis axes (the mean heading), the walker rotates the hip's CMP shift by the stance heading:
  they differ by at most half a step's turn.

| setting            | unit  | default | range     | meaning                                    |
|--------------------|-------|---------|-----------|--------------------------------------------|
| com_height         | m     | None    | [0.6, 0.8] | COM height kept by the pelvis height (None: the scenario's robot.com_height) |
| com_blend          | 1/s   | 5       | [0, 1000] | pull of c_d toward the measured COM         |
| velocity_blend     | 1/s   | 5       | [0, 1000] | pull of v_d toward the measured velocity    |
| ankle_damping      | N m s/rad | 100 | [0, 1e4]  | D of the ankle damping control (0: off)     |
| ankle_return_time  | s     | 0.5     | (0, 10]   | T: the ankle offset returns to 0            |
| ankle_offset_max   | rad   | 0.2     | [0, 0.5]  | clamp of the ankle target offset            |
| posture_gain       | 1/s   | 0       | [0, 100]  | integral gain keeping the pelvis upright (0: off; 10 removes the 5 deg drift of the flat walk but lowers the debris and push results) |
| ankle_torque       | -     | false   | bool      | loaded ankles torque-controlled to the commanded ZMP (instead of damping control) |
| zmp_gain           | -     | 0       | [0, 10]   | proportional gain of the COM-ZMP stabiliser (CMP shift per m of ZMP error) |
| zmp_integral       | 1/s   | 20      | [0, 100]  | integral gain of the COM-ZMP stabiliser (0: off) |
| zmp_filter         | s     | 0.01    | [0, 1]    | time constant of the low-pass on the ZMP error |
| zmp_integral_max   | m     | 0.05    | [0, 0.1]  | clamp of the integral's CMP shift            |
| zmp_error_clip     | m     | 0.1     | [0, 0.2]  | per-sample clip of the ZMP error             |
| soft_landing       | -     | true    | bool      | minimum-jerk swing foot landing at zero velocity (false: the walker's Bezier curve) |
| swing_height       | m     | 0.06    | [0, 0.3]  | peak swing height with soft_landing          |
| touchdown_force    | -     | 0.1     | [0, 1]    | late touchdown: a foot the walker has landed keeps moving down until its force sensor carries this share of m g (0: off) |
| touchdown_speed    | m/s   | 0.3     | (0, 2]    | descent of such a foot below the floor target    |
| touchdown_depth    | m     | 0.03    | [0, 0.1]  | deepest target of that descent                   |

Late touchdown (``touchdown()``): the position servos lag the IK targets, so a swing foot can be
still in the air at the walker's (adapted) touchdown time (measured: 13 mm above the floor after a
step the NMPC shortened and lengthened again); the walker then commands the ZMP on that foot while
the body still stands on the other one. Such a foot keeps descending (its target below the floor)
until it carries load; as the humanoids' late touchdown (humanoid_walk.WalkGains.touchdown_force).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..errors import ScenarioError
from .ik import leg_ik
from .model import Biped
from .stance import mean_heading, rot_z

EYE = np.eye(3)


@dataclass
class WholeBodySettings:
    com_height: Optional[float] = None
    com_blend: float = 5.0
    velocity_blend: float = 5.0
    ankle_damping: float = 100.0
    ankle_return_time: float = 0.5
    ankle_offset_max: float = 0.2
    posture_gain: float = 0.0
    ankle_torque: bool = False
    zmp_gain: float = 0.0
    zmp_integral: float = 20.0
    zmp_filter: float = 0.01
    zmp_integral_max: float = 0.05
    zmp_error_clip: float = 0.1
    soft_landing: bool = True
    swing_height: float = 0.06
    touchdown_force: float = 0.1
    touchdown_speed: float = 0.3
    touchdown_depth: float = 0.03

    def validate(self) -> None:
        """Raises ScenarioError naming the field (``fullbody.wholebody.<name>``) and its range."""
        checks = [("com_height", self.com_height is None or 0.6 <= self.com_height <= 0.8, "None or in [0.6, 0.8] m"),
                  ("com_blend", 0.0 <= self.com_blend <= 1000.0, "in [0, 1000] 1/s"),
                  ("velocity_blend", 0.0 <= self.velocity_blend <= 1000.0, "in [0, 1000] 1/s"),
                  ("ankle_damping", 0.0 <= self.ankle_damping <= 1e4, "in [0, 1e4] N m s/rad"),
                  ("ankle_return_time", 0.0 < self.ankle_return_time <= 10.0, "in (0, 10] s"),
                  ("ankle_offset_max", 0.0 <= self.ankle_offset_max <= 0.5, "in [0, 0.5] rad"),
                  ("posture_gain", 0.0 <= self.posture_gain <= 100.0, "in [0, 100] 1/s"),
                  ("ankle_torque", isinstance(self.ankle_torque, bool), "a bool"),
                  ("zmp_gain", 0.0 <= self.zmp_gain <= 10.0, "in [0, 10]"),
                  ("zmp_integral", 0.0 <= self.zmp_integral <= 100.0, "in [0, 100] 1/s"),
                  ("zmp_filter", 0.0 <= self.zmp_filter <= 1.0, "in [0, 1] s"),
                  ("zmp_integral_max", 0.0 <= self.zmp_integral_max <= 0.1, "in [0, 0.1] m"),
                  ("zmp_error_clip", 0.0 <= self.zmp_error_clip <= 0.2, "in [0, 0.2] m"),
                  ("soft_landing", isinstance(self.soft_landing, bool), "a bool"),
                  ("swing_height", 0.0 <= self.swing_height <= 0.3, "in [0, 0.3] m"),
                  ("touchdown_force", 0.0 <= self.touchdown_force <= 1.0, "in [0, 1] (share of m g)"),
                  ("touchdown_speed", 0.0 < self.touchdown_speed <= 2.0, "in (0, 2] m/s"),
                  ("touchdown_depth", 0.0 <= self.touchdown_depth <= 0.1, "in [0, 0.1] m")]
        for name, ok, rng in checks:
            if not ok:
                raise ScenarioError(f"fullbody.wholebody.{name}", f"must be {rng}, got {getattr(self, name)!r}")


class WholeBody:
    def __init__(self, biped: Biped, omega: float, tick: float, settings: WholeBodySettings):
        self.b = biped
        self.omega = omega
        self.omega2 = omega * omega
        self.tick = tick
        self.s = settings
        self.c_d = np.zeros(2)
        self.v_d = np.zeros(2)
        self.theta = np.zeros(2)  # (roll, pitch)
        self.theta_rate = np.zeros(2)
        self.pelvis_z = 0.8
        self._q = np.zeros(6)
        self._hip = np.zeros(3)
        self._ankle = np.zeros(3)
        self._pelvis = np.zeros(3)
        self.tilt_cmd = np.zeros(2)  # (roll, pitch) of the pelvis in the IK [rad]
        self._rot = np.eye(3)
        self._off = np.zeros(3)
        self.ankle_offset = {"l": np.zeros(2), "r": np.zeros(2)}  # (pitch, roll) [rad]
        self._ankle_ids = {sd: (biped.leg_ctrl[sd][4], biped.leg_ctrl[sd][5]) for sd in "lr"}
        self._tau_mode = np.zeros(2, dtype=bool)
        self._tau_target = np.zeros((2, 2))
        self.zmp_err = np.zeros(2)  # filtered measured - commanded ZMP [m]
        self.zmp_int = np.zeros(2)  # its integral term [m]
        self._swing_start = np.zeros(2)  # lift-off point of the current swing [m]
        self._swing_phase = None
        self.p_eff = np.zeros(2)  # the CMP the desired COM is integrated under [m]
        self.pelvis_yaw = 0.0  # heading of the pelvis in the IK [rad]
        self.foot_yaw = {"l": 0.0, "r": 0.0}  # the feet's commanded headings (set_foot_yaw) [rad]
        self._foot_rot = {"l": np.eye(3), "r": np.eye(3)}
        self._yaw_rot = np.eye(3)
        self._pelvis_rot = np.eye(3)
        self.landed = [True, True]  # per foot (left, right): carries load since the walker landed it
        self._descent = [0.0, 0.0]  # [m] how far a foot not landed yet is commanded below the floor

    def pose(self, pelvis: np.ndarray, left: np.ndarray, right: np.ndarray, theta: np.ndarray,
             left_yaw: float = 0.0, right_yaw: float = 0.0) -> None:
        """Set qpos to the pose with the pelvis at ``pelvis`` (heading: the feet's mean) and the
        soles at left/right with headings left_yaw/right_yaw [rad]."""
        d = self.b.data
        yaw = mean_heading(left_yaw, right_yaw)
        d.qpos[:3] = pelvis
        d.qpos[3:7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
        d.qvel[:] = 0.0
        prot = rot_z(yaw)
        for side, foot, fy in (("l", left, left_yaw), ("r", right, right_yaw)):
            self._leg(side, pelvis, foot, rot_z(fy), prot)
            d.qpos[self.b.leg_qpos[side]] = self._q
        d.qpos[self.b.waist_qpos] = theta

    def _leg(self, side: str, pelvis: np.ndarray, sole: np.ndarray, foot_rot: np.ndarray,
             pelvis_rot: np.ndarray = EYE) -> np.ndarray:
        np.dot(pelvis_rot, self.b.hip_offset[side], out=self._off)
        np.add(pelvis, self._off, out=self._hip)
        self._ankle[:] = sole
        self._ankle[2] += self.b.ankle_height
        return leg_ik(self._hip, pelvis_rot, self._ankle, foot_rot, self.b.thigh, self.b.shank, self._q)

    def start(self, com: np.ndarray, pelvis_z: float, pelvis_yaw: float = 0.0) -> None:
        self.pelvis_yaw = pelvis_yaw
        self.c_d[:] = com[:2]
        self.v_d[:] = 0.0
        self.theta[:] = 0.0
        self.theta_rate[:] = 0.0
        self.pelvis_z = pelvis_z
        self.tilt_cmd[:] = 0.0
        for v in self.ankle_offset.values():
            v[:] = 0.0
        self.zmp_err[:] = 0.0
        self.zmp_int[:] = 0.0
        self._swing_phase = None
        self.landed = [True, True]
        self._descent = [0.0, 0.0]

    def touchdown(self, support: int, forces: np.ndarray, left: np.ndarray, right: np.ndarray) -> None:
        """Late touchdown (support: 0 double, 1 left, 2 right; forces: the last tick's foot_forces()):
        a foot the walker has put in stance that does not carry ``touchdown_force`` m g yet keeps
        moving down at ``touchdown_speed`` (target z below the floor, at most ``touchdown_depth``).
        Edits left/right z in place."""
        s = self.s
        threshold = s.touchdown_force * self.b.mass * 9.81
        for k, foot in enumerate((left, right)):
            stance = support == 0 or support == k + 1
            if not stance:
                self.landed[k] = False
                self._descent[k] = 0.0
                continue
            if self.landed[k] or s.touchdown_force <= 0.0 or forces[k, 0] >= threshold:
                self.landed[k] = True
                self._descent[k] = 0.0
                continue
            self._descent[k] = min(s.touchdown_depth, self._descent[k] + s.touchdown_speed * self.tick)
            foot[2] -= self._descent[k]

    def swing(self, support: int, time_in_phase: float, step_duration: float, target: np.ndarray,
              left: np.ndarray, right: np.ndarray) -> None:
        """soft_landing: replace the walker's swing curve (a cubic Bezier that lands with a vertical
        speed of 3 x 0.75 lift_height / T and a horizontal one) by a minimum-jerk path from the
        lift-off point to the (adapted) swing target, s = t_s / (T - tick), horizontal
        10 s^3 - 15 s^4 + 6 s^5 (zero velocity and acceleration at both ends) and height
        swing_height (3125/108) s^3 (1 - s)^2 (peak swing_height at s = 0.6; zero velocity and
        acceleration at lift-off, zero velocity at touchdown). Edits left/right in place."""
        if not self.s.soft_landing or support == 0:
            self._swing_phase = None
            return
        foot = right if support == 1 else left
        if self._swing_phase != support:  # first tick of the single support: the lift-off point
            self._swing_phase = support
            self._swing_start[:] = foot[:2]
        span = max(step_duration - self.tick, self.tick)
        u = min(1.0, max(0.0, time_in_phase / span))
        mj = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        foot[0] = self._swing_start[0] + (target[0] - self._swing_start[0]) * mj
        foot[1] = self._swing_start[1] + (target[1] - self._swing_start[1]) * mj
        w = 1.0 - u
        foot[2] = self.s.swing_height * (3125.0 / 108.0) * u * u * u * w * w  # peak swing_height at u = 0.6

    def stabilise(self, zmp_cmd: np.ndarray, forces: np.ndarray) -> None:
        """COM-ZMP feedback on the measured centre of pressure: e = measured - commanded ZMP (each
        sample clipped to +-zmp_error_clip, then low-passed with time constant zmp_filter), and
        its integral zmp_integral * int e (clamped to +-zmp_integral_max). control() integrates
        the desired COM under CMP - zmp_gain e - integral, so a ZMP running ahead of the command
        accelerates the COM forward (the ZMP moves back). Held while the feet carry < 50 N."""
        s, h = self.s, self.tick
        fz = forces[0, 0] + forces[1, 0]
        if fz < 50.0:
            return
        c = s.zmp_error_clip
        ex = min(c, max(-c, (forces[0, 1] + forces[1, 1]) / fz - zmp_cmd[0]))
        ey = min(c, max(-c, (forces[0, 2] + forces[1, 2]) / fz - zmp_cmd[1]))
        a = 1.0 if s.zmp_filter <= h else h / s.zmp_filter
        self.zmp_err[0] += a * (ex - self.zmp_err[0])
        self.zmp_err[1] += a * (ey - self.zmp_err[1])
        self.zmp_int += s.zmp_integral * h * self.zmp_err
        np.clip(self.zmp_int, -s.zmp_integral_max, s.zmp_integral_max, out=self.zmp_int)

    def set_foot_yaw(self, left_yaw: float, right_yaw: float) -> None:
        """The feet's headings of this tick [rad] (the walker's left/right_foot_yaw), read by
        ankle_control()/ankle_torques() and control()."""
        self.foot_yaw["l"], self.foot_yaw["r"] = left_yaw, right_yaw

    def ankle_torques(self, support: int, zmp: np.ndarray, forces: np.ndarray) -> None:
        """Torque mode: every loaded foot gets the ankle torque that puts its centre of pressure at
        its share of the commanded ZMP (double support: the ZMP split along the line between the
        feet); stored as the servo target q + tau/kp + kv q'/kp (the servo then applies tau)."""
        d, m = self.b.data, self.b.model
        pl, pr = d.xpos[self.b.feet["l"]], d.xpos[self.b.feet["r"]]
        fl, fr = forces[0, 0], forces[1, 0]
        total = fl + fr
        self._tau_mode[:] = False
        if total < 50.0:
            return
        # centre of the feet weighted by the measured loads; each foot's COP moves with the ZMP error
        cx = (fl * pl[0] + fr * pr[0]) / total
        cy = (fl * pl[1] + fr * pr[1]) / total
        half_x, half_y = 0.5 * self.b.foot_size[0] - 0.005, 0.5 * self.b.foot_size[1] - 0.005
        for k, (side, f, p) in enumerate((("l", fl, pl), ("r", fr, pr))):
            if f < 20.0:
                continue
            ex, ey = self._in_foot_axes(side, zmp[0] - cx, zmp[1] - cy)  # the sole's own axes
            dx = min(half_x, max(-half_x, ex))
            dy = min(half_y, max(-half_y, ey))
            ip, ir = self._ankle_ids[side]
            for j, (a, tau) in enumerate(((ip, dx * f), (ir, -dy * f))):
                jnt = m.actuator_trnid[a, 0]
                q, qd = d.qpos[m.jnt_qposadr[jnt]], d.qvel[m.jnt_dofadr[jnt]]
                kp, kv = m.actuator_gainprm[a, 0], -m.actuator_biasprm[a, 2]
                self._tau_target[k, j] = q + (tau + kv * qd) / kp
                self._tau_mode[k] = True

    def _in_foot_axes(self, side: str, x: float, y: float):
        """(x, y) [world] in the axes of the foot's commanded heading (its ankle pitch/roll axes)."""
        yaw = self.foot_yaw[side]
        if yaw == 0.0:
            return x, y
        c, s = math.cos(yaw), math.sin(yaw)
        return c * x + s * y, -s * x + c * y

    def ankle_control(self, support: int, zmp: np.ndarray, forces: np.ndarray) -> None:
        """Damping control of the stance ankle (support: 0 double, 1 left, 2 right)."""
        s, h, d = self.s, self.tick, self.b.data
        if s.ankle_torque:
            self.ankle_torques(support, zmp, forces)
            return
        for k, side in enumerate("lr"):
            off = self.ankle_offset[side]
            stance = (support == 1 and side == "l") or (support == 2 and side == "r")
            if stance and s.ankle_damping > 0.0 and forces[k, 0] > 50.0:
                fz = forces[k, 0]
                ankle = d.xpos[self.b.feet[side]]
                ex, ey = self._in_foot_axes(side, zmp[0] - ankle[0], zmp[1] - ankle[1])
                tau_d_pitch = ex * fz
                tau_d_roll = -ey * fz
                ip, ir = self._ankle_ids[side]
                off[0] += h * ((tau_d_pitch - d.actuator_force[ip]) / s.ankle_damping - off[0] / s.ankle_return_time)
                off[1] += h * ((tau_d_roll - d.actuator_force[ir]) / s.ankle_damping - off[1] / s.ankle_return_time)
                np.clip(off, -s.ankle_offset_max, s.ankle_offset_max, out=off)
            else:
                off -= h * off / s.ankle_return_time

    def control(self, com: np.ndarray, com_vel: np.ndarray, pelvis: np.ndarray, pelvis_mat: np.ndarray,
                cmp: np.ndarray, hip_accel: np.ndarray, left: np.ndarray, right: np.ndarray, ctrl: np.ndarray) -> None:
        """One tick: writes the actuator targets into ctrl (pelvis_mat: measured, row-major 9). The
        feet head set_foot_yaw()'s headings, the pelvis their mean."""
        left_yaw, right_yaw = self.foot_yaw["l"], self.foot_yaw["r"]
        h, s = self.tick, self.s
        # pelvis posture: integral action on the measured roll (about x) and pitch (about y)
        # (Z-Y-X angles: roll and pitch in the pelvis's own heading)
        roll = math.atan2(pelvis_mat[7], pelvis_mat[8])
        pitch = -math.asin(max(-1.0, min(1.0, pelvis_mat[6])))
        self.tilt_cmd[0] -= s.posture_gain * h * roll
        self.tilt_cmd[1] -= s.posture_gain * h * pitch
        np.clip(self.tilt_cmd, -0.3, 0.3, out=self.tilt_cmd)
        cr, sr = math.cos(self.tilt_cmd[0]), math.sin(self.tilt_cmd[0])
        cp, sp = math.cos(self.tilt_cmd[1]), math.sin(self.tilt_cmd[1])
        R = self._rot  # Ry(pitch) Rx(roll)
        R[0, 0], R[0, 1], R[0, 2] = cp, sp * sr, sp * cr
        R[1, 0], R[1, 1], R[1, 2] = 0.0, cr, -sr
        R[2, 0], R[2, 1], R[2, 2] = -sp, cp * sr, cp * cr
        turning = left_yaw != 0.0 or right_yaw != 0.0 or self.pelvis_yaw != 0.0
        if turning:  # the pelvis heads the feet's mean heading: Rz(yaw) Ry(pitch) Rx(roll)
            self.pelvis_yaw = mean_heading(left_yaw, right_yaw)
            np.dot(rot_z(self.pelvis_yaw, self._yaw_rot), R, out=self._pelvis_rot)
            R = self._pelvis_rot
        # desired COM: LIPM under the commanded CMP + pull toward the measurement
        pe = self.p_eff
        pe[:] = cmp
        pe -= s.zmp_gain * self.zmp_err
        pe -= self.zmp_int
        a = self.omega2 * (self.c_d - pe)
        self.v_d += a * h
        self.c_d += self.v_d * h
        self.c_d += min(1.0, s.com_blend * h) * (com[:2] - self.c_d)
        self.v_d += min(1.0, s.velocity_blend * h) * (com_vel[:2] - self.v_d)
        # torso flywheel
        self.theta_rate += hip_accel * h
        self.theta += self.theta_rate * h
        # pelvis
        p = self._pelvis
        p[0] = self.c_d[0] + (pelvis[0] - com[0])
        p[1] = self.c_d[1] + (pelvis[1] - com[1])
        p[2] = self.pelvis_z
        for side, foot, fy in (("l", left, left_yaw), ("r", right, right_yaw)):
            self._leg(side, p, foot, rot_z(fy, self._foot_rot[side]) if turning else EYE, R)
            self._q[4] += self.ankle_offset[side][0]
            self._q[5] += self.ankle_offset[side][1]
            k = 0 if side == "l" else 1
            if s.ankle_torque and self._tau_mode[k]:
                self._q[4], self._q[5] = self._tau_target[k]
            ctrl[self.b.leg_ctrl[side]] = self._q
        ctrl[self.b.waist_ctrl] = self.theta
