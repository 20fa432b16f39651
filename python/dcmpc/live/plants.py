"""The plants of the live mode, one tick at a time: the LIPFM (``LipfmPlant``, drawn in MuJoCo), the
humanoids of example-robot-data under the whole-body torque QP (``HumanoidPlant``: G1, Talos) and the
Gazelle-like MJCF under its position-servo whole-body layer (``GazellePlant``).

A plant measures (``measure() -> dcm, torso angle, torso rate``), turns the walker's targets of one tick
into its own commands (``control(targets, push)``; ``targets``: a :class:`Targets`), advances one tick
(``step()``) and says whether it fell (``fall_reason()``). ``external`` (MuJoCo's ``xfrc_applied`` rows
the viewer's mouse perturbation wrote, or zeros) is added to the scripted push every tick.

The humanoid plant is the per-tick body of :func:`dcmpc.fullbody.humanoid_walk.walk_humanoid` (the same
tasks, gains, late touchdown and fall tests, its public pieces reused), and the Gazelle-like plant that of
:func:`dcmpc.fullbody.simulate.simulate_fullbody` (WholeBody's calls in the same order), cut into calls so
that the live loop can interleave the viewer, keys and a controller switch; the batch functions stay as
they are (the batch runs and their tests use them).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np


@dataclass
class Targets:
    """What a plant needs from the walker (or the standing hold) for one tick, SI units, world frame."""

    support: int = 0                       # 0 both feet, 1 left, 2 right
    cmp: np.ndarray = field(default_factory=lambda: np.zeros(2))
    zmp: np.ndarray = field(default_factory=lambda: np.zeros(2))
    hip: np.ndarray = field(default_factory=lambda: np.zeros(2))   # (roll, pitch) [rad/s^2]
    left: np.ndarray = field(default_factory=lambda: np.zeros(3))  # walker foot points [m]
    right: np.ndarray = field(default_factory=lambda: np.zeros(3))
    time_in_phase: float = 0.0   # [s]
    step_duration: float = 0.0   # [s] this phase's duration as adapted (0: standing)
    swing_target: np.ndarray = field(default_factory=lambda: np.zeros(2))  # where the swing foot lands [m]
    left_yaw: float = 0.0        # the walker's foot headings [rad]
    right_yaw: float = 0.0
    frame_yaw: float = 0.0       # heading of the controller's (stance) axes [rad]


LIPFM_XML = """
<mujoco model="lipfm">
  <option timestep="0.001" gravity="0 0 0"/>
  <visual><headlight ambient="0.5 0.5 0.5" diffuse="0.5 0.5 0.5"/><global offwidth="1280" offheight="720"/></visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.65 0.75 0.85" rgb2="0.25 0.3 0.35" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="0"/>
    <body name="com" pos="0 0 0.8">
      <freejoint name="com"/>
      <geom name="com" type="sphere" size="0.06" rgba="0.12 0.45 0.9 1" mass="{mass}" contype="0" conaffinity="0"/>
    </body>
    <body name="left_foot" mocap="true">
      <geom type="box" size="{hl} {hw} 0.01" rgba="0.2 0.2 0.8 0.9" contype="0" conaffinity="0"/>
    </body>
    <body name="right_foot" mocap="true">
      <geom type="box" size="{hl} {hw} 0.01" rgba="0.8 0.2 0.2 0.9" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


def _contact_or_non_finite(body: Optional[str], qpos: np.ndarray) -> Optional[str]:
    """The fall tests the two MuJoCo bodies share: a link other than a sole on the ground (``body``, the
    name ``non_foot_ground_contact()`` returned, or None), a non-finite joint state."""
    if body is not None:
        return f"{body} touched the ground"
    if not np.all(np.isfinite(qpos)):
        return "non-finite state"
    return None


class LipfmPlant:
    """The linear inverted pendulum with flywheel: c'' = omega^2 (c - p_cmp) + F / m (p_cmp: the walker's CMP,
    which holds the hip strategy), the torso angle integrated from the applied hip acceleration. Drawn as a
    MuJoCo scene (COM sphere, the feet as mocap boxes); the viewer's mouse force on the COM sphere acts as a push."""

    name = "lipfm"

    def __init__(self, core) -> None:
        import mujoco

        self.robot = core.robot
        self.tick = core.settings.tick
        self.omega = self.robot.omega()
        self.mass = self.robot.mass
        self.z = self.robot.com_height
        self.fall_dcm_error = core.settings.fall_dcm_error
        xml = LIPFM_XML.replace("{hl}", f"{self.robot.foot_length / 2:.4f}").replace(
            "{hw}", f"{self.robot.foot_width / 2:.4f}").replace("{mass}", f"{self.mass:.4f}")
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.model.opt.timestep = self.tick
        self.data = mujoco.MjData(self.model)
        self.root = self.model.body("com").id
        self._mocap = (self.model.body("left_foot").mocapid[0], self.model.body("right_foot").mocapid[0])
        self.external = np.zeros((self.model.nbody, 6))
        self.origin = np.array(core.gait.origin, dtype=float)
        self.reset()

    def reset(self, origin: Optional[np.ndarray] = None) -> None:
        if origin is not None:
            self.origin = np.asarray(origin, dtype=float)
        self.c = self.origin.copy()
        self.cd = np.zeros(2)
        self.theta = np.zeros(2)
        self.rate = np.zeros(2)
        self.dcm_error = 0.0
        self._force = np.zeros(2)
        self._cmp = self.c.copy()
        self.left = np.r_[self.origin + (0, self.robot.pelvis_width / 2), 0.0]
        self.right = np.r_[self.origin - (0, self.robot.pelvis_width / 2), 0.0]
        self.sync_model()

    def measure(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.c + self.cd / self.omega, self.theta.copy(), self.rate.copy()

    def com(self) -> np.ndarray:
        return np.r_[self.c, self.z]

    def control(self, t: Targets, push: np.ndarray, dcm_error: float = 0.0) -> None:
        self._cmp = np.asarray(t.cmp, dtype=float).copy()
        self.rate += np.asarray(t.hip) * self.tick
        self.theta += self.rate * self.tick
        self.left, self.right = np.asarray(t.left, float).copy(), np.asarray(t.right, float).copy()
        self._force = np.asarray(push, dtype=float)[:2] + self.external[self.root, :2]
        self.dcm_error = dcm_error

    def step(self) -> None:
        acc = self.omega ** 2 * (self.c - self._cmp) + self._force / self.mass
        self.cd += acc * self.tick  # semi-implicit Euler at the control tick
        self.c += self.cd * self.tick

    def fall_reason(self) -> Optional[str]:
        if not np.all(np.isfinite(self.c)):
            return "non-finite state"
        if self.dcm_error > self.fall_dcm_error:
            return f"DCM error above {self.fall_dcm_error:g} m (fall_dcm_error)"
        return None

    def feet(self) -> Tuple[np.ndarray, np.ndarray]:
        return self.left[:2].copy(), self.right[:2].copy()

    def sync_model(self) -> None:
        """The MuJoCo scene from the LIPFM state (before drawing)."""
        import mujoco

        d = self.data
        d.qpos[:3] = (self.c[0], self.c[1], self.z)
        d.qpos[3:7] = (1, 0, 0, 0)
        d.qvel[:] = 0.0
        d.mocap_pos[self._mocap[0]] = (self.left[0], self.left[1], max(self.left[2], 0.0) + 0.01)
        d.mocap_pos[self._mocap[1]] = (self.right[0], self.right[1], max(self.right[2], 0.0) + 0.01)
        d.time = 0.0
        mujoco.mj_forward(self.model, d)

    @property
    def robot_geoms(self):
        m = self.model
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]  # the COM sphere and the feet


class HumanoidPlant:
    """G1 or Talos in MuJoCo under the whole-body torque QP (see the module docstring)."""

    def __init__(self, robot: str, core, params, gains=None, qp_settings=None) -> None:
        import mujoco
        import pinocchio as pin

        from ..fullbody.humanoid_model import Humanoid
        from ..fullbody.humanoid_walk import JOINT_LIMIT_HORIZON, SETTLE_TIME, SOFT_SWING, SoftSwing, WalkGains
        from ..fullbody.torque_qp import TorqueQp, TorqueQpSettings

        self.name = robot
        self.gk = gains or WalkGains()
        self.core = core
        self.params = params
        self.h = Humanoid(robot)
        self.model, self.data = self.h.model, self.h.data
        self.tick = core.settings.tick
        self.model.opt.timestep = self.tick
        self.omega = core.robot.omega()
        self.J = (core.robot.inertia_roll, core.robot.inertia_pitch)
        self.centre = np.array([params.zmp_centre[0], params.zmp_centre[1], 0.0])
        self.centre_of = (self.centre, self.centre * (1, -1, 1))
        self.ankle_height = -float(np.mean(self.h.sole_points[0][:, 2]))
        self.root = self.model.body(self.h.spec.root).id
        # drawing only: a brighter headlight and floor than the model's defaults
        self.model.vis.headlight.ambient[:] = (0.45, 0.45, 0.45)
        self.model.vis.headlight.diffuse[:] = (0.6, 0.6, 0.6)
        self.model.geom_rgba[self.h.floor] = (0.78, 0.8, 0.82, 1.0)
        if qp_settings is None:  # the walk's per-robot default (humanoid_walk.JOINT_LIMIT_HORIZON)
            qp_settings = TorqueQpSettings(joint_limit_horizon=JOINT_LIMIT_HORIZON.get(robot, 0.05))
        self._TorqueQp, self._qp_settings = TorqueQp, qp_settings
        soft = self.gk.soft_swing if self.gk.soft_swing is not None else SOFT_SWING.get(robot, False)
        self._soft_swing = ((lambda: SoftSwing(self.gk.soft_swing_height, self.gk.soft_swing_target_speed_max,
                                               bool(self.gk.soft_swing_target_velocity))) if soft else (lambda: None))
        self.mg = self.h.mass * 9.81
        self.external = np.zeros((self.model.nbody, 6))
        self._settle_time = SETTLE_TIME
        self._pin, self._mujoco = pin, mujoco
        self.origin = np.array(core.gait.origin, dtype=float)
        self.reset()

    def reset(self, origin: Optional[np.ndarray] = None) -> None:
        mujoco, pin = self._mujoco, self._pin
        h, m, d = self.h, self.model, self.data
        if origin is not None:
            self.origin = np.asarray(origin, dtype=float)
        mujoco.mj_resetData(m, d)
        q0 = h.standing_configuration(self.origin[0] - self.centre[0], self.origin[1])
        h.set_mujoco_state(q0)
        mujoco.mj_forward(m, d)
        self.qp = self._TorqueQp(self.h, self._qp_settings)  # cold (no warm start from before a fall)
        self.soft_swing = self._soft_swing()  # the walk's swing-foot path (humanoid_walk.SoftSwing), or None
        self.z_com = pin.centerOfMass(h.pin_model, h.pin_data, q0)[2]
        c_start = np.array([self.origin[0], self.origin[1], self.z_com])
        self.theta, self.rate = np.zeros(2), np.zeros(2)
        zero2 = np.zeros(2)
        for _ in range(int(round(self._settle_time / self.tick))):
            q, v = h.pin_state()
            c = pin.centerOfMass(h.pin_model, h.pin_data, q, v)
            cd = h.pin_data.vcom[0].copy()
            pin.framesForwardKinematics(h.pin_model, h.pin_data, q)
            acc_xy = 100.0 * (c_start[:2] - c[:2]) - 20.0 * cd[:2]
            tau, _, _, _ = self.qp.solve(q, v, (True, True), self._targets(q, v, c, cd, acc_xy, zero2, (None, None)))
            h.apply_torques(tau)
            mujoco.mj_step(m, d)
        from ..fullbody.humanoid_walk import foot_forces

        self._foot_forces = foot_forces
        self.forces = np.zeros((2, 3))
        foot_forces(h, self.forces)
        self.landed = [True, True]
        self.foot_prev = [None, None]
        self.foot_vel = [np.zeros(3), np.zeros(3)]
        self.z_root0 = d.qpos[2]
        self.heading_prev = 0.0
        self.yaw_prev, self.yaw_rate, self.yaw_accel = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        self.qp_failures = 0
        self.qp_time_us = 0.0
        self.dcm_error = 0.0

    def _targets(self, q, v, c, cd, acc_xy, hip, swing, frame_yaw=0.0, heading=0.0, heading_rate=0.0):
        from ..fullbody.humanoid_walk import task_targets

        # the walk's targets; the pelvis task off, as on a footstep plan in walk_humanoid (the live
        # walk is a plan from the velocity command; the G1 turning walk fell with the task)
        return task_targets(self.h, self.gk, self.J, self.z_com, 0.0, q, v, c, cd, acc_xy, hip, self.theta,
                            self.rate, swing, frame_yaw, heading, heading_rate)

    def measure(self):
        pin, h = self._pin, self.h
        self._q, self._v = h.pin_state()
        self._c = pin.centerOfMass(h.pin_model, h.pin_data, self._q, self._v)
        self._cd = h.pin_data.vcom[0].copy()
        return self._c[:2] + self._cd[:2] / self.omega, self.theta.copy(), self.rate.copy()

    def com(self) -> np.ndarray:
        return self._c.copy()

    def control(self, t: Targets, push: np.ndarray, dcm_error: float = 0.0) -> None:
        import time

        pin, h, gk, d = self._pin, self.h, self.gk, self.data
        pm, pd = h.pin_model, h.pin_data
        q, v, c, cd = self._q, self._v, self._c, self._cd
        self.dcm_error = dcm_error
        walker_stance = (t.support != 2, t.support != 1)
        for side in (0, 1):
            if not walker_stance[side]:
                self.landed[side] = False
            elif not self.landed[side] and (gk.touchdown_force <= 0.0 or
                                            self.forces[side, 0] >= gk.touchdown_force * self.mg):
                self.landed[side] = True
        stance = (walker_stance[0] and self.landed[0], walker_stance[1] and self.landed[1])
        hip = np.asarray(t.hip, dtype=float)
        self.rate += hip * self.tick
        self.theta += self.rate * self.tick
        from ..fullbody.humanoid_walk import swing_foot_accel
        from ..fullbody.stance import mean_heading, rot_z

        foot_yaw = (float(t.left_yaw), float(t.right_yaw))
        heading = mean_heading(*foot_yaw)
        heading_rate = np.arctan2(np.sin(heading - self.heading_prev), np.cos(heading - self.heading_prev)) / self.tick
        self.heading_prev = heading
        for side in (0, 1):  # the feet's commanded yaw rate and acceleration (finite differences)
            w = np.arctan2(np.sin(foot_yaw[side] - self.yaw_prev[side]),
                           np.cos(foot_yaw[side] - self.yaw_prev[side])) / self.tick
            self.yaw_accel[side] = (w - self.yaw_rate[side]) / self.tick
            self.yaw_rate[side] = w
            self.yaw_prev[side] = foot_yaw[side]
        pin.framesForwardKinematics(pm, pd, q)
        swing = [None, None]
        for side, foot in ((0, t.left), (1, t.right)):
            p = np.array(foot, dtype=float)
            p -= self.centre_of[side] if foot_yaw[side] == 0.0 else rot_z(foot_yaw[side]) @ self.centre_of[side]
            p[2] = foot[2] + self.ankle_height
            if self.foot_prev[side] is None:
                self.foot_prev[side] = p.copy()
            vel = (p - self.foot_prev[side]) / self.tick
            accff = (vel - self.foot_vel[side]) / self.tick
            self.foot_vel[side], self.foot_prev[side] = vel, p.copy()
            if self.soft_swing is not None:  # as in walk_humanoid: the landing ankle point, lands at rest
                if walker_stance[side]:
                    self.soft_swing.reset(side)
                else:
                    tgt = np.array((t.swing_target[0], t.swing_target[1], 0.0))
                    tgt -= self.centre_of[side] if foot_yaw[side] == 0.0 else rot_z(foot_yaw[side]) @ self.centre_of[side]
                    p, vel, accff = self.soft_swing.update(side, p, tgt, self.ankle_height, float(t.time_in_phase),
                                                           float(t.step_duration), self.tick)
            if not stance[side]:
                swing[side] = swing_foot_accel(h, gk, side, p, vel, accff, walker_stance[side], foot_yaw[side],
                                               self.yaw_rate[side], self.yaw_accel[side], self.tick)
        acc_xy = self.omega ** 2 * (c[:2] - np.asarray(t.cmp, dtype=float))
        t0 = time.perf_counter()
        tau, _, _, ok = self.qp.solve(q, v, stance, self._targets(q, v, c, cd, acc_xy, hip, swing,
                                                                  float(t.frame_yaw), heading, heading_rate))
        self.qp_time_us = 1e6 * (time.perf_counter() - t0)
        self.qp_failures += int(not ok)
        h.apply_torques(tau)
        d.xfrc_applied[:] = self.external
        d.xfrc_applied[self.root, :2] += np.asarray(push, dtype=float)[:2]

    def step(self) -> None:
        self._mujoco.mj_step(self.model, self.data)
        self._foot_forces(self.h, self.forces)

    def fall_reason(self) -> Optional[str]:
        d, gk = self.data, self.gk
        if d.qpos[2] < gk.fall_height * self.z_root0:
            return "root link below %.0f %% of its standing height" % (100 * gk.fall_height)
        if d.xmat[self.root][8] < np.cos(gk.fall_tilt):
            return "root link tilted more than %.2f rad" % gk.fall_tilt
        return _contact_or_non_finite(self.h.non_foot_ground_contact(), d.qpos)

    def feet(self):
        """The walker's foot points (ZMP-region centres) of the feet where they stand now [m]."""
        pin, h = self._pin, self.h
        pd = h.pin_data
        out = []
        for side in (0, 1):  # (centre_of is in the foot's axes: act() rotates it with the foot)
            p = pd.oMf[h.foot_frames[side]].act(self.centre_of[side])
            out.append(np.array(p[:2]))
        return out[0], out[1]

    def sync_model(self) -> None:
        pass

    @property
    def robot_geoms(self):
        m = self.model
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]


class GazellePlant:
    """The Gazelle-like MJCF (position servos + IK, fullbody/wholebody.py); the feet follow the walker's headings."""

    name = "gazelle-like"

    def __init__(self, core, settings=None) -> None:
        import mujoco

        from ..fullbody.model import Biped
        from ..fullbody.simulate import SETTLE_DROP, SETTLE_TIME, FullBodySettings
        from ..fullbody.wholebody import WholeBody

        self._mujoco = mujoco
        self.core = core
        self.settings = settings or FullBodySettings()
        self.settings.validate()
        self.tick = core.settings.tick
        self.biped = Biped()
        self.model, self.data = self.biped.model, self.biped.data
        self.model.opt.timestep = self.tick
        self.omega = core.robot.omega()
        self.wb = WholeBody(self.biped, self.omega, self.tick, self.settings.wholebody)
        self.root = self.biped.pelvis
        self.external = np.zeros((self.model.nbody, 6))
        self._settle = (SETTLE_TIME, SETTLE_DROP)
        self.origin = np.array(core.gait.origin, dtype=float)
        self.forces = np.zeros((2, 3))
        self.reset()

    def reset(self, origin: Optional[np.ndarray] = None) -> None:
        mujoco, b, wb, d, m = self._mujoco, self.biped, self.wb, self.data, self.model
        if origin is not None:
            self.origin = np.asarray(origin, dtype=float)
        mujoco.mj_resetData(m, d)
        half = 0.5 * self.core.robot.pelvis_width
        o = self.origin
        feet0 = (np.array([o[0], o[1] + half, 0.0]), np.array([o[0], o[1] - half, 0.0]))
        z_com = self.settings.wholebody.com_height or self.core.robot.com_height
        pelvis = np.array([o[0], o[1], z_com + 0.06])
        for _ in range(20):
            wb.pose(pelvis, feet0[0], feet0[1], np.zeros(2), 0.0, 0.0)
            mujoco.mj_forward(m, d)
            err = np.array([o[0], o[1], z_com]) - b.com()
            pelvis += err
            if np.max(np.abs(err)) < 1e-7:
                break
        d.ctrl[b.leg_ctrl["l"]] = d.qpos[b.leg_qpos["l"]]
        d.ctrl[b.leg_ctrl["r"]] = d.qpos[b.leg_qpos["r"]]
        d.ctrl[b.waist_ctrl] = 0.0
        d.qpos[2] += self._settle[1]
        for _ in range(int(round(self._settle[0] / m.opt.timestep))):
            mujoco.mj_step(m, d)
        wb.start(b.com().copy(), float(pelvis[2]), 0.0)
        wb.set_foot_yaw(0.0, 0.0)
        self.dcm_error = 0.0
        self._left, self._right = feet0[0].copy(), feet0[1].copy()

    def measure(self):
        b = self.biped
        self._com = b.com().copy()
        self._vel = b.com_velocity().copy()
        return self._com[:2] + self._vel[:2] / self.omega, self.wb.theta.copy(), self.wb.theta_rate.copy()

    def com(self) -> np.ndarray:
        return self._com.copy()

    def control(self, t: Targets, push: np.ndarray, dcm_error: float = 0.0) -> None:
        b, wb, d = self.biped, self.wb, self.data
        self.dcm_error = dcm_error
        left, right = np.asarray(t.left, dtype=float).copy(), np.asarray(t.right, dtype=float).copy()
        if t.step_duration > 0.0:
            wb.swing(t.support, t.time_in_phase, t.step_duration, np.asarray(t.swing_target, dtype=float), left, right)
        wb.touchdown(t.support, self.forces, left, right)  # the late touchdown (self.forces: the last tick's)
        wb.set_foot_yaw(float(t.left_yaw), float(t.right_yaw))
        b.foot_forces(self.forces)
        zmp = np.asarray(t.zmp, dtype=float)
        wb.stabilise(zmp, self.forces)
        wb.ankle_control(t.support, zmp, self.forces)
        wb.control(self._com, self._vel, d.xpos[b.pelvis], d.xmat[b.pelvis], np.asarray(t.cmp, dtype=float),
                   np.asarray(t.hip, dtype=float), left, right, d.ctrl)
        self._left, self._right = left, right
        d.xfrc_applied[:] = self.external
        d.xfrc_applied[b.pelvis, :2] += np.asarray(push, dtype=float)[:2]

    def step(self) -> None:
        self._mujoco.mj_step(self.model, self.data)

    def fall_reason(self) -> Optional[str]:
        d, b = self.data, self.biped
        if d.xpos[b.pelvis][2] < self.settings.fall_pelvis_height:
            return "pelvis below %.2f m" % self.settings.fall_pelvis_height
        return _contact_or_non_finite(b.non_foot_ground_contact(), d.qpos)

    def feet(self):
        d, b = self.data, self.biped
        return d.xpos[b.feet["l"]][:2].copy(), d.xpos[b.feet["r"]][:2].copy()

    def sync_model(self) -> None:
        pass

    @property
    def robot_geoms(self):
        m = self.model
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
