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
* Feet: the walker's left/right foot positions (swing curve to the adapted foothold, landing
  at the adapted touchdown time), flat, yaw 0; analytic leg IK (ik.py) for both legs.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..errors import ScenarioError
from .ik import leg_ik
from .model import Biped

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

    def validate(self) -> None:
        """Raises ScenarioError naming the field (``fullbody.wholebody.<name>``) and its range."""
        checks = [("com_height", self.com_height is None or 0.6 <= self.com_height <= 0.8, "None or in [0.6, 0.8] m"),
                  ("com_blend", 0.0 <= self.com_blend <= 1000.0, "in [0, 1000] 1/s"),
                  ("velocity_blend", 0.0 <= self.velocity_blend <= 1000.0, "in [0, 1000] 1/s"),
                  ("ankle_damping", 0.0 <= self.ankle_damping <= 1e4, "in [0, 1e4] N m s/rad"),
                  ("ankle_return_time", 0.0 < self.ankle_return_time <= 10.0, "in (0, 10] s"),
                  ("ankle_offset_max", 0.0 <= self.ankle_offset_max <= 0.5, "in [0, 0.5] rad"),
                  ("posture_gain", 0.0 <= self.posture_gain <= 100.0, "in [0, 100] 1/s"),
                  ("ankle_torque", isinstance(self.ankle_torque, bool), "a bool")]
        for name, ok, rng in checks:
            if not ok:
                raise ScenarioError(f"fullbody.wholebody.{name}", f"must be {rng}, got {getattr(self, name)!r}")


class WholeBody:
    def __init__(self, biped: Biped, omega: float, tick: float, settings: WholeBodySettings):
        self.b = biped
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

    def pose(self, pelvis: np.ndarray, left: np.ndarray, right: np.ndarray, theta: np.ndarray) -> None:
        """Set qpos to the pose with the pelvis at ``pelvis`` and the soles at left/right."""
        d = self.b.data
        d.qpos[:3] = pelvis
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[:] = 0.0
        for side, foot in (("l", left), ("r", right)):
            self._leg(side, pelvis, foot, EYE)
            d.qpos[self.b.leg_qpos[side]] = self._q
        d.qpos[self.b.waist_qpos] = theta

    def _leg(self, side: str, pelvis: np.ndarray, sole: np.ndarray, foot_rot: np.ndarray,
             pelvis_rot: np.ndarray = EYE) -> np.ndarray:
        np.dot(pelvis_rot, self.b.hip_offset[side], out=self._off)
        np.add(pelvis, self._off, out=self._hip)
        self._ankle[:] = sole
        self._ankle[2] += self.b.ankle_height
        return leg_ik(self._hip, pelvis_rot, self._ankle, foot_rot, self.b.thigh, self.b.shank, self._q)

    def start(self, com: np.ndarray, pelvis_z: float) -> None:
        self.c_d[:] = com[:2]
        self.v_d[:] = 0.0
        self.theta[:] = 0.0
        self.theta_rate[:] = 0.0
        self.pelvis_z = pelvis_z
        self.tilt_cmd[:] = 0.0
        for v in self.ankle_offset.values():
            v[:] = 0.0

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
        ex, ey = zmp[0] - cx, zmp[1] - cy
        half_x, half_y = 0.5 * self.b.foot_size[0] - 0.005, 0.5 * self.b.foot_size[1] - 0.005
        for k, (side, f, p) in enumerate((("l", fl, pl), ("r", fr, pr))):
            if f < 20.0:
                continue
            dx = min(half_x, max(-half_x, ex))
            dy = min(half_y, max(-half_y, ey))
            ip, ir = self._ankle_ids[side]
            for j, (a, tau) in enumerate(((ip, dx * f), (ir, -dy * f))):
                jnt = m.actuator_trnid[a, 0]
                q, qd = d.qpos[m.jnt_qposadr[jnt]], d.qvel[m.jnt_dofadr[jnt]]
                kp, kv = m.actuator_gainprm[a, 0], -m.actuator_biasprm[a, 2]
                self._tau_target[k, j] = q + (tau + kv * qd) / kp
                self._tau_mode[k] = True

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
                tau_d_pitch = (zmp[0] - ankle[0]) * fz
                tau_d_roll = -(zmp[1] - ankle[1]) * fz
                ip, ir = self._ankle_ids[side]
                off[0] += h * ((tau_d_pitch - d.actuator_force[ip]) / s.ankle_damping - off[0] / s.ankle_return_time)
                off[1] += h * ((tau_d_roll - d.actuator_force[ir]) / s.ankle_damping - off[1] / s.ankle_return_time)
                np.clip(off, -s.ankle_offset_max, s.ankle_offset_max, out=off)
            else:
                off -= h * off / s.ankle_return_time

    def control(self, com: np.ndarray, com_vel: np.ndarray, pelvis: np.ndarray, pelvis_mat: np.ndarray,
                cmp: np.ndarray, hip_accel: np.ndarray, left: np.ndarray, right: np.ndarray, ctrl: np.ndarray) -> None:
        """One tick: writes the actuator targets into ctrl (pelvis_mat: measured, row-major 9)."""
        h, s = self.tick, self.s
        # pelvis posture: integral action on the measured roll (about x) and pitch (about y)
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
        # desired COM: LIPM under the commanded CMP + pull toward the measurement
        a = self.omega2 * (self.c_d - cmp)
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
        for side, foot in (("l", left), ("r", right)):
            self._leg(side, p, foot, EYE, R)
            self._q[4] += self.ankle_offset[side][0]
            self._q[5] += self.ankle_offset[side][1]
            k = 0 if side == "l" else 1
            if s.ankle_torque and self._tau_mode[k]:
                self._q[4], self._q[5] = self._tau_target[k]
            ctrl[self.b.leg_ctrl[side]] = self._q
        ctrl[self.b.waist_ctrl] = self.theta
