"""Whole-body torque QP on Pinocchio, solved by ProxQP (dense) every 1 ms tick.

Unknowns x = (vdot [nv], f [3 per sole contact point, world frame]); the joint torques follow from
the actuated rows of the dynamics, tau = M_a vdot + h_a - J_a^T f, so that

* equality: floating-base dynamics M_u vdot + h_u = J_u^T f (the 6 unactuated rows) and, for each
  stance foot, no sole acceleration J_foot vdot + Jdot_foot v = -k_v J_foot v (6 rows; a swing
  foot's rows are zero);
* inequalities: per contact point 0 <= f_z <= f_max (0 on a swing foot), friction pyramid
  |f_x|, |f_y| <= mu f_z (so the CoP of each sole stays in the hull of its contact points, i.e.
  inside the sole), and -tau_max <= tau <= tau_max;
* tasks (weighted least squares): centroidal linear momentum (COM acceleration, from the NMPC's CMP
  c'' = omega^2 (c - p_cmp) plus the layer's feedback), centroidal angular momentum rate (the hip
  strategy: L_x' = -J_roll theta''_roll, L_y' = J_pitch theta''_pitch, so that
  p_cmp = p_zmp + (J_pitch theta''_pitch, J_roll theta''_roll)/(m g) as in the walker), swing-foot
  acceleration, torso orientation, root link (pelvis) roll and pitch (optional: yaw is left free),
  joint posture, and a small force regulariser.

| weight / gain   | unit   | default | meaning                                       |
|-----------------|--------|---------|-----------------------------------------------|
| w_com           | -      | 1e3     | COM acceleration task                         |
| w_angular       | -      | 10      | angular momentum rate task                    |
| w_foot          | -      | 1e3     | swing foot acceleration task                  |
| w_torso         | -      | 1e2     | torso orientation task                        |
| w_pelvis        | -      | 10      | root link (pelvis) roll/pitch task, when the targets give one |
| w_posture       | -      | 0.01    | joint posture task                            |
| w_force         | -      | 1e-5    | force regulariser (1/N^2)                     |
| mu              | -      | 0.7     | friction coefficient of the pyramid (floor 1.0)|
| f_max           | N      | 2 m g   | upper bound of one point's normal force       |
| contact_kv      | 1/s    | 10      | damping of the stance-foot velocity           |
| eps_abs         | -      | 1e-9    | ProxQP absolute tolerance                     |
| max_iter        | -      | 300     | ProxQP iteration cap per solve (bounds a tick's cost; a capped solve counts as failed) |
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np


@dataclass
class TorqueQpSettings:
    w_com: float = 1e3
    w_angular: float = 10.0
    w_foot: float = 1e3
    w_torso: float = 1e2
    w_pelvis: float = 10.0
    w_posture: float = 0.01
    w_force: float = 1e-5
    mu: float = 0.7
    f_max: Optional[float] = None
    contact_kv: float = 10.0
    eps_abs: float = 1e-9
    max_iter: int = 300


@dataclass
class QpTargets:
    """Desired accelerations of one tick (world frame, SI)."""
    com_accel: np.ndarray                       # (3,) m/s^2
    angular_momentum_rate: np.ndarray           # (3,) N m about the COM
    torso_angular_accel: np.ndarray             # (3,) rad/s^2 of the torso link
    posture_accel: np.ndarray                   # (nv - 6,) rad/s^2
    swing_accel: Sequence[Optional[np.ndarray]] = (None, None)  # per foot: (6,) lin + ang, or None (stance)
    pelvis_angular_accel: Optional[np.ndarray] = None  # (2,) rad/s^2 of the root link about world x, y (None: no task)


def skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class TorqueQp:
    """Build once per robot; ``solve(q, v, stance, targets)`` per tick -> (tau, vdot, f, ok)."""

    def __init__(self, humanoid, settings: Optional[TorqueQpSettings] = None):
        import proxsuite

        self.h = humanoid
        self.s = settings or TorqueQpSettings()
        self.nv = nv = humanoid.nv
        self.na = nv - 6
        self.npts = [len(p) for p in humanoid.sole_points]
        self.nf = 3 * sum(self.npts)
        self.n = nv + self.nf
        self.n_eq = 6 + 12
        self.n_in = 5 * sum(self.npts) + self.na
        self.qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        self.qp.settings.eps_abs = self.s.eps_abs
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = self.s.max_iter
        self.qp.settings.verbose = False
        self.qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._initialised = False
        self._stance = (True, True)
        self.cold_solves = 0
        n = self.n
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        self.A = np.zeros((self.n_eq, n))
        self.b = np.zeros(self.n_eq)
        self.C = np.zeros((self.n_in, n))
        self.l = np.zeros(self.n_in)
        self.u = np.zeros(self.n_in)
        self.Jc = np.zeros((self.nf, nv))   # contact point Jacobians (world, linear)
        self.M = np.zeros((nv, nv))
        self.nle = np.zeros(nv)
        self.f_max = self.s.f_max if self.s.f_max is not None else 2.0 * humanoid.mass * 9.81
        # friction rows are constant: per point (fz, fx - mu fz, fx + mu fz, fy - mu fz, fy + mu fz)
        mu = self.s.mu
        for k in range(sum(self.npts)):
            r, c = 5 * k, nv + 3 * k
            self.C[r, c + 2] = 1.0
            self.C[r + 1, c], self.C[r + 1, c + 2] = 1.0, -mu
            self.C[r + 2, c], self.C[r + 2, c + 2] = 1.0, mu
            self.C[r + 3, c + 1], self.C[r + 3, c + 2] = 1.0, -mu
            self.C[r + 4, c + 1], self.C[r + 4, c + 2] = 1.0, mu
            self.l[r + 1: r + 5] = (-np.inf, 0.0, -np.inf, 0.0)
            self.u[r + 1: r + 5] = (0.0, np.inf, 0.0, np.inf)
        self._joint_diag = np.arange(6, nv)
        self._force_diag = np.arange(nv, n)
        self._diag = np.arange(n)
        self.last_tau = np.zeros(self.na)
        self.last_f = np.zeros(self.nf)
        self.last_vdot = np.zeros(nv)

    def _kinematics(self, q, v):
        import pinocchio as pin

        h, pm, pd = self.h, self.h.pin_model, self.h.pin_data
        pin.forwardKinematics(pm, pd, q, v, np.zeros(self.nv))  # accelerations = the drift (vdot = 0)
        pin.computeJointJacobians(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        self.M[:] = pin.crba(pm, pd, q)
        self.M[:] = np.triu(self.M) + np.triu(self.M, 1).T
        self.nle[:] = pin.nonLinearEffects(pm, pd, q, v)
        pin.computeCentroidalMapTimeVariation(pm, pd, q, v)
        self.Ag, self.dAg_v = pd.Ag.copy(), pd.dAg @ v
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.J_feet, self.drift_feet = [], []
        k = 0
        for side, fid in enumerate(h.foot_frames):
            J = pin.getFrameJacobian(pm, pd, fid, lwa)
            a = pin.getFrameClassicalAcceleration(pm, pd, fid, lwa)
            self.J_feet.append(J)
            self.drift_feet.append(np.r_[a.linear, a.angular])
            R, o = pd.oMf[fid].rotation, pd.oMf[fid].translation
            for p in h.sole_points[side]:
                r = R @ p
                self.Jc[3 * k: 3 * k + 3] = J[:3] - skew(r) @ J[3:]
                k += 1
        self.J_torso = pin.getFrameJacobian(pm, pd, h.torso_frame, lwa)[3:]
        self.drift_torso = pin.getFrameClassicalAcceleration(pm, pd, h.torso_frame, lwa).angular.copy()
        self.J_root = pin.getFrameJacobian(pm, pd, h.root_frame, lwa)[3:5]
        self.drift_root = pin.getFrameClassicalAcceleration(pm, pd, h.root_frame, lwa).angular[:2].copy()

    def solve(self, q: np.ndarray, v: np.ndarray, stance: Sequence[bool], t: QpTargets):
        """One QP. ``stance[side]``: that foot is in contact. Returns (tau [na], vdot [nv], f [nf], ok)."""
        s, nv, na = self.s, self.nv, self.na
        self._kinematics(q, v)
        H, g, A, b, C, l, u = self.H, self.g, self.A, self.b, self.C, self.l, self.u
        H[:] = 0.0
        g[:] = 0.0

        def task(Ja, rhs, w):  # w ||Ja vdot - rhs||^2 on the vdot block
            H[:nv, :nv] += w * Ja.T @ Ja
            g[:nv] -= w * Ja.T @ rhs

        m = self.h.mass
        task(self.Ag[:3] / m, t.com_accel - self.dAg_v[:3] / m, s.w_com)
        task(self.Ag[3:], t.angular_momentum_rate - self.dAg_v[3:], s.w_angular)
        task(self.J_torso, t.torso_angular_accel - self.drift_torso, s.w_torso)
        if t.pelvis_angular_accel is not None:
            task(self.J_root, t.pelvis_angular_accel - self.drift_root, s.w_pelvis)
        joints = self._joint_diag  # the posture task's Jacobian is the joint selection: add w on the diagonal
        H[joints, joints] += s.w_posture
        g[6:nv] -= s.w_posture * t.posture_accel
        for side in (0, 1):
            if not stance[side] and t.swing_accel[side] is not None:
                task(self.J_feet[side], t.swing_accel[side] - self.drift_feet[side], s.w_foot)
        forces = self._force_diag
        H[forces, forces] += s.w_force
        H[self._diag, self._diag] += 1e-9  # strictly convex
        # equalities: base dynamics, stance feet
        JcT = self.Jc.T
        A[:] = 0.0
        b[:] = 0.0
        A[:6, :nv] = self.M[:6]
        A[:6, nv:] = -JcT[:6]
        b[:6] = -self.nle[:6]
        for side in (0, 1):
            if stance[side]:
                r = 6 + 6 * side
                A[r:r + 6, :nv] = self.J_feet[side]
                b[r:r + 6] = -self.drift_feet[side] - s.contact_kv * (self.J_feet[side] @ v)
        # inequalities: normal force range (0 on a swing foot), torque limits
        k = 0
        for side in (0, 1):
            for _ in range(self.npts[side]):
                l[5 * k] = 0.0
                u[5 * k] = self.f_max if stance[side] else 0.0
                k += 1
        r0 = 5 * k
        C[r0:, :nv] = self.M[6:]
        C[r0:, nv:] = -JcT[6:]
        l[r0:] = -self.h.tau_max - self.nle[6:]
        u[r0:] = self.h.tau_max - self.nle[6:]
        # warm start from the last tick, cold after a contact switch; a warm start that fails (ProxQP
        # then reports a spurious primal infeasibility) is repeated cold
        stance = (bool(stance[0]), bool(stance[1]))
        if not self._initialised or stance != self._stance:
            self._cold()
        else:
            self.qp.update(H, g, A, b, C, l, u)
            self.qp.solve()
            if not self._solved():
                self._cold()
        self._initialised, self._stance = True, stance
        x = self.qp.results.x
        ok = self._solved()
        vdot, f = x[:nv], x[nv:]
        tau = self.M[6:] @ vdot + self.nle[6:] - JcT[6:] @ f
        if ok:
            self.last_tau[:], self.last_f[:], self.last_vdot[:] = tau, f, vdot
        return np.clip(self.last_tau, -self.h.tau_max, self.h.tau_max), self.last_vdot, self.last_f, ok

    def _cold(self) -> None:
        import proxsuite

        guess = proxsuite.proxqp.InitialGuess
        self.qp.settings.initial_guess = guess.NO_INITIAL_GUESS
        self.qp.init(self.H, self.g, self.A, self.b, self.C, self.l, self.u)
        self.qp.solve()
        self.qp.settings.initial_guess = guess.WARM_START_WITH_PREVIOUS_RESULT
        self.cold_solves += 1

    def _solved(self) -> bool:
        return bool(np.all(np.isfinite(self.qp.results.x))) and str(self.qp.results.info.status).endswith("SOLVED")

    def dynamics_residual(self, vdot: np.ndarray, f: np.ndarray, tau: np.ndarray) -> float:
        """max |M vdot + h - S^T tau - J_c^T f| of the last tick's model."""
        r = self.M @ vdot + self.nle - self.Jc.T @ f
        r[6:] -= tau
        return float(np.max(np.abs(r)))
