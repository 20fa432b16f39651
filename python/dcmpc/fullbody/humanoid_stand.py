"""A humanoid standing in MuJoCo under the torque QP (both feet in contact), with an optional
horizontal push on the root link (pelvis) — the balance test of the whole-body controller.

Per 1 ms tick: the perfect floating-base estimate and the joint encoders (MuJoCo qpos/qvel) ->
Pinocchio -> targets -> TorqueQp -> joint torques -> mj_step. COM target: the DCM feedback of the
LIPM, c'' = omega^2 (c - p_cmp) with p_cmp = xi + k_dcm (xi - xi_ref) (xi = c + c'/omega, xi_ref the
standing COM), vertical PD on the COM height; angular momentum rate -k_L L (the QP trades it
against the COM task when the soles cannot hold the CMP: the hip strategy); torso upright, joints
to the walking posture.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Dict, Optional, Sequence

import numpy as np

from .torque_qp import QpTargets, TorqueQp, TorqueQpSettings


@dataclass
class StandGains:
    k_dcm: float = 2.0      # [-] DCM feedback
    kp_z: float = 400.0     # [1/s^2] COM height
    kd_z: float = 40.0      # [1/s]
    k_angular: float = 5.0  # [1/s] angular momentum damping
    kp_torso: float = 400.0  # [1/s^2]
    kd_torso: float = 40.0  # [1/s]
    kp_posture: float = 100.0  # [1/s^2]
    kd_posture: float = 20.0  # [1/s]


def _rotation_error(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world) that rotates R to the identity (small-angle log of R^T)."""
    import pinocchio as pin

    return -pin.log3(R) if np.isfinite(R).all() else np.zeros(3)


def stand(h, push_force: Sequence[float] = (0.0, 0.0), push_start: float = 0.5, push_duration: float = 0.05,
          t_end: float = 2.0, gains: Optional[StandGains] = None, qp_settings: Optional[TorqueQpSettings] = None,
          check_every: int = 0) -> Dict[str, object]:
    """Stand for ``t_end`` s; push the root link with ``push_force`` [N] (x, y) during
    [push_start, push_start + push_duration). Returns a summary (fell, times, QP residuals)."""
    import mujoco
    import pinocchio as pin

    gk = gains or StandGains()
    m, d = h.model, h.data
    mujoco.mj_resetData(m, d)
    q0 = h.standing_configuration()
    h.set_mujoco_state(q0)
    mujoco.mj_forward(m, d)
    qp = TorqueQp(h, qp_settings)
    pm, pd = h.pin_model, h.pin_data
    c_ref = pin.centerOfMass(pm, pd, q0).copy()
    omega = np.sqrt(9.81 / c_ref[2])
    root = m.body(h.spec.root).id
    ticks = int(round(t_end / m.opt.timestep))
    fell, fall_time, fall_reason = False, None, None
    max_residual, max_contact_acc, failures = 0.0, 0.0, 0
    min_fz_margin, max_friction_ratio = np.inf, 0.0
    max_dcm = 0.0
    qp_time = 0.0
    stance = (True, True)
    t = 0.0
    for k in range(ticks):
        t = k * m.opt.timestep
        q, v = h.pin_state()
        c = pin.centerOfMass(pm, pd, q, v)
        cd = pd.vcom[0]
        xi = c[:2] + cd[:2] / omega
        max_dcm = max(max_dcm, float(np.hypot(*(xi - c_ref[:2]))))
        p_cmp = xi + gk.k_dcm * (xi - c_ref[:2])
        acc = np.r_[omega ** 2 * (c[:2] - p_cmp), gk.kp_z * (c_ref[2] - c[2]) - gk.kd_z * cd[2]]
        pin.computeCentroidalMomentum(pm, pd, q, v)
        L = pd.hg.angular
        Rt = pd.oMf[h.torso_frame].rotation if k else np.eye(3)
        pin.framesForwardKinematics(pm, pd, q)
        Rt = pd.oMf[h.torso_frame].rotation
        wt = pin.getFrameVelocity(pm, pd, h.torso_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).angular
        targets = QpTargets(
            com_accel=acc, angular_momentum_rate=-gk.k_angular * L,
            torso_angular_accel=gk.kp_torso * _rotation_error(Rt) - gk.kd_torso * wt,
            posture_accel=gk.kp_posture * (h.q_posture - q[7:]) - gk.kd_posture * v[6:])
        t0 = time.perf_counter()
        tau, vdot, f, ok = qp.solve(q, v, stance, targets)
        qp_time += time.perf_counter() - t0
        failures += int(not ok)
        if check_every and k % check_every == 0 and ok:
            max_residual = max(max_residual, qp.dynamics_residual(vdot, f, qp.M[6:] @ vdot + qp.nle[6:] - qp.Jc.T[6:] @ f))
            for side in (0, 1):
                a = qp.J_feet[side] @ vdot + qp.drift_feet[side] + qp.s.contact_kv * (qp.J_feet[side] @ v)
                max_contact_acc = max(max_contact_acc, float(np.max(np.abs(a))))
            fz = f[2::3]
            min_fz_margin = min(min_fz_margin, float(fz.min()))
            ratio = np.hypot(f[0::3], f[1::3]) / np.maximum(fz, 1e-9)
            max_friction_ratio = max(max_friction_ratio, float(np.max(np.where(fz > 1e-6, ratio, 0.0))))
        h.apply_torques(tau)
        d.xfrc_applied[root, :] = 0.0
        if push_start <= t < push_start + push_duration - 1e-12:
            d.xfrc_applied[root, :2] = push_force
        mujoco.mj_step(m, d)
        reason = None
        if d.qpos[2] < 0.5 * q0[2]:
            reason = "root link below half its standing height"
        else:
            body = h.non_foot_ground_contact()
            if body is not None:
                reason = f"{body} touched the ground"
        if reason is None and not np.all(np.isfinite(d.qpos)):
            reason = "non-finite state"
        if reason is not None:
            fell, fall_time, fall_reason = True, t, reason
            break
    return {"fell": fell, "fall_time_s": fall_time, "fall_reason": fall_reason, "qp_failures": failures,
            "max_dynamics_residual": max_residual, "max_contact_acceleration": max_contact_acc,
            "min_normal_force_N": min_fz_margin, "max_friction_ratio": max_friction_ratio,
            "max_dcm_error_m": max_dcm, "qp_time_per_tick_s": qp_time / max(1, k + 1),
            "final_com": c.tolist(), "com_ref": c_ref.tolist()}


def standing_capture_limit_of(h, params, axis: int, push_duration: float = 0.05) -> float:
    """The LIPFM capture limit [N] (ankle + hip, no step) of humanoid ``h`` standing in its walking
    posture, for a push along +axis (0: x, 1: y), with the derived ``params`` (robot_parameters).
    Support: the hull of both soles' contact points relative to the COM; along x also within
    2 tau_max / (m g) of the ankles (each ankle carries half the weight)."""
    import pinocchio as pin

    from .capture import standing_capture_limit

    q0 = h.standing_configuration()
    pm, pd = h.pin_model, h.pin_data
    c = pin.centerOfMass(pm, pd, q0)
    pin.framesForwardKinematics(pm, pd, q0)
    pts = np.array([pd.oMf[f].act(p) for f, ps in zip(h.foot_frames, h.sole_points) for p in ps])
    lo, hi = pts[:, axis].min() - c[axis], pts[:, axis].max() - c[axis]
    if axis == 0:
        ankle = 0.5 * (pd.oMf[h.foot_frames[0]].translation[0] + pd.oMf[h.foot_frames[1]].translation[0]) - c[0]
        lo, hi = max(lo, ankle - 2.0 * params.ankle_zmp_x), min(hi, ankle + 2.0 * params.ankle_zmp_x)
    k = 1 - axis  # pitch (index 1) moves the CMP in x, roll (index 0) in y
    inertia = params.inertia_pitch if axis == 0 else params.inertia_roll
    return standing_capture_limit(params.mass, params.com_height, inertia, lo, hi, params.torso_accel_max[k],
                                  params.torso_angle_min[k], params.torso_angle_max[k],
                                  params.torso_velocity_max[k], push_duration)
