"""Whole-body torque QP on Pinocchio, solved every 1 ms tick by DAQP (dual active set, default) or
ProxQP (dense).

Unknowns x = (vdot [nv], f [3 per contact point of each *stance* sole, world frame]); the joint
torques follow from the actuated rows of the dynamics, tau = M_a vdot + h_a - J_a^T f, so that

* equality: floating-base dynamics M_u vdot + h_u = J_u^T f (the 6 unactuated rows) and, for each
  stance foot, no sole acceleration J_foot vdot + Jdot_foot v = -k_v J_foot v (6 rows);
* inequalities: per stance contact point 0 <= f_z <= f_max, friction pyramid |f_x|, |f_y| <= mu f_z
  (so the CoP of each sole stays in the hull of its contact points, i.e. inside the sole),
  -tau_max <= tau <= tau_max, and the joint position limits as acceleration bounds: each joint's
  position after ``joint_limit_horizon`` T at the tick's acceleration stays inside its URDF range,
  2 (q_min - q - v T) / T^2 <= vdot_j <= 2 (q_max - q - v T) / T^2 (MuJoCo stops a joint at its
  range; without the rows the QP did not know it: G1's trailing knee ran onto its stop, straight, and
  the swing foot then lost its task at lift-off in pushed walks);
* a swing foot carries no force: its contact points are not unknowns of the QP (the returned f holds
  zeros there), which is the same optimum as bounding them to zero, in a smaller problem;
* tasks (weighted least squares): centroidal linear momentum (COM acceleration, from the NMPC's CMP
  c'' = omega^2 (c - p_cmp) plus the layer's feedback), centroidal angular momentum rate (the hip
  strategy: L_x' = -J_roll theta''_roll, L_y' = J_pitch theta''_pitch, so that
  p_cmp = p_zmp + (J_pitch theta''_pitch, J_roll theta''_roll)/(m g) as in the walker), swing-foot
  acceleration, torso orientation, root link (pelvis) roll and pitch, optionally also yaw,
  joint posture, and a small force regulariser.

The centroidal map comes from the joint-space inertia: with the free-flyer velocity in the base
frame, the base rows of M v are the robot's spatial momentum in the base frame, so
A_g = X_G* M[:6] (X_G* the dual transform to the COM with world axes), and the Newton-Euler
equation of the whole body, h_G' = X_G* (M[:6] vdot + h[:6]) + (m g, 0), gives
Adot_g v = X_G* h[:6] + (m g, 0) (checked against Pinocchio's computeCentroidalMapTimeVariation in
the tests). Every per-tick array is allocated once per robot and stance combination; the solvers'
own outputs are the only per-tick allocations (vectors of the problem's size).

| setting / weight | unit   | default | meaning                                       |
|-----------------|--------|---------|-----------------------------------------------|
| w_com           | -      | 1e3     | COM acceleration task                         |
| w_angular       | -      | 10      | angular momentum rate task                    |
| w_foot          | -      | 1e3     | swing foot acceleration task                  |
| w_torso         | -      | 1e2     | torso orientation task                        |
| w_pelvis        | -      | 10      | root link (pelvis) roll/pitch(/yaw) task, when the targets give one |
| w_posture       | -      | 0.01    | joint posture task                            |
| w_force         | -      | 1e-5    | force regulariser (1/N^2)                     |
| mu              | -      | 0.7     | friction coefficient of the pyramid (floor 1.0)|
| f_max           | N      | 2 m g   | upper bound of one point's normal force       |
| contact_kv      | 1/s    | 10      | damping of the stance-foot velocity           |
| solver          | -      | "daqp"  | "daqp" (PyPI ``daqp``, MIT) or "proxqp" (``proxsuite``) |
| eps_abs         | -      | 1e-9    | ProxQP absolute tolerance; DAQP's primal tolerance |
| max_iter        | -      | 300     | iteration cap per solve (ProxQP: iterations; DAQP: 10x this many active-set changes); a capped solve counts as failed |
| w_contact_soft  | -      | 1e6     | weight of the stance-sole acceleration rows in the fallback QP (0: no fallback) |
| joint_limit_horizon | s  | 0.05    | look-ahead T of the joint-limit acceleration bounds (0: no joint-limit rows) |

DAQP is warm-started with the last tick's active set (its multipliers) while the stance does not
change; ProxQP keeps one problem per stance combination, ``update()`` + warm start from the last
result while the stance is unchanged, ``init()`` (cold) after a switch. A failed warm solve is
repeated cold. When the cold solve fails too (the stance-sole rows conflict with the torque limits
and the unilateral forces: e.g. a sole rolling over its edge that the contact rows ask to stop within
one tick, measured on recorded G1 ticks), a **fallback QP** is solved: the same problem with the
stance soles' acceleration rows moved from the equalities into the cost (weight ``w_contact_soft``),
the floating-base dynamics, the friction pyramids, 0 <= f_z <= f_max and the torque limits kept hard,
the joint-limit rows left out. It cannot be infeasible: f = 0, tau = 0, vdot = -M^-1 h (free fall)
satisfies every hard row. Its
solution is returned with ``ok = True``; ``status`` says which one solved ("ok", "soft" or "failed"),
``soft_solves`` counts the fallback ticks. Only if the fallback fails too (not observed) are the last
torques kept (``ok = False``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

SOLVERS = ("daqp", "proxqp")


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
    solver: str = "daqp"
    eps_abs: float = 1e-9
    max_iter: int = 300
    w_contact_soft: float = 1e6
    joint_limit_horizon: float = 0.05


@dataclass
class QpTargets:
    """Desired accelerations of one tick (world frame, SI)."""
    com_accel: np.ndarray                       # (3,) m/s^2
    angular_momentum_rate: np.ndarray           # (3,) N m about the COM
    torso_angular_accel: np.ndarray             # (3,) rad/s^2 of the torso link
    posture_accel: np.ndarray                   # (nv - 6,) rad/s^2
    swing_accel: Sequence[Optional[np.ndarray]] = (None, None)  # per foot: (6,) lin + ang, or None (stance)
    # (2,) rad/s^2 of the root link about world x, y (yaw free), or (3,) about x, y, z; None: no task
    pelvis_angular_accel: Optional[np.ndarray] = None


def skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class _Problem:
    """The preallocated QP of one stance combination: x = (vdot, f of the stance soles' points)."""

    def __init__(self, qp: "TorqueQp", stance):
        nv, na = qp.nv, qp.na
        self.stance = stance
        self.sides = [s for s in (0, 1) if stance[s]]
        # rows of the full force vector (all points) that are unknowns here
        # (a slice: the stance soles' points are contiguous, left before right)
        self.frows = slice(qp.foff[self.sides[0]], qp.foff[self.sides[-1] + 1]) if self.sides else slice(0, 0)
        self.npt = (self.frows.stop - self.frows.start) // 3
        self.nf = 3 * self.npt
        self.n = n = nv + self.nf
        self.n_eq = 6 + 6 * len(self.sides)
        self.n_lim = na if qp.s.joint_limit_horizon > 0.0 else 0
        self.n_in = 5 * self.npt + na + self.n_lim
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        # constraints, equalities first: A_all = [A; C], lo <= A_all x <= up
        self.A_all = np.zeros((self.n_eq + self.n_in, n))
        self.lo = np.zeros(self.n_eq + self.n_in)
        self.up = np.zeros(self.n_eq + self.n_in)
        self.A, self.b = self.A_all[:self.n_eq], self.lo[:self.n_eq]
        self.C = self.A_all[self.n_eq:]
        self.l, self.u = self.lo[self.n_eq:], self.up[self.n_eq:]
        self.sense = np.zeros(self.n_eq + self.n_in, dtype=np.int32)
        self.sense[:self.n_eq] = 5  # DAQP: equality
        mu = qp.s.mu
        for k in range(self.npt):  # per point (fz, fx - mu fz, fx + mu fz, fy - mu fz, fy + mu fz)
            r, c = 5 * k, nv + 3 * k
            C = self.C
            C[r, c + 2] = 1.0
            C[r + 1, c], C[r + 1, c + 2] = 1.0, -mu
            C[r + 2, c], C[r + 2, c + 2] = 1.0, mu
            C[r + 3, c + 1], C[r + 3, c + 2] = 1.0, -mu
            C[r + 4, c + 1], C[r + 4, c + 2] = 1.0, mu
            self.l[r:r + 5] = (0.0, -np.inf, 0.0, -np.inf, 0.0)
            self.u[r:r + 5] = (qp.f_max, 0.0, np.inf, 0.0, np.inf)
        self.r_tau = 5 * self.npt
        self.r_lim = self.r_tau + na   # the joint-limit rows (vdot_j, j actuated), bounds set per tick
        for j in range(self.n_lim):
            self.C[self.r_lim + j, 6 + j] = 1.0
        # constant regularisers on the diagonal of H: the force block is diagonal and constant
        self.reg_v = np.full(nv, 1e-9)
        self.reg_v[6:] += qp.s.w_posture
        self.H_diag_v = self.H.reshape(-1)[::n + 1][:nv]  # a view of the vdot block's diagonal
        self.H[np.arange(nv, n), np.arange(nv, n)] = qp.s.w_force + 1e-9
        self.daqp = None           # DAQP's workspace of this combination (set up once)
        self.proxqp = None         # ProxQP's problem object of this combination
        self.proxqp_warm = False
        # the fallback (module docstring): the stance-sole rows 6..n_eq in the cost, the rest as above
        self.H_soft = np.zeros((n, n))
        self.g_soft = np.zeros(n)
        self.lo_soft = self.lo.copy()
        self.up_soft = self.up.copy()
        self.sense_soft = self.sense.copy()
        self.sense_soft[6:self.n_eq] = 0          # DAQP: an inequality with infinite bounds (no row)
        self.lo_soft[6:self.n_eq] = -np.inf
        self.up_soft[6:self.n_eq] = np.inf
        self.lo_soft[self.n_eq + self.r_lim:] = -np.inf   # no joint-limit rows in the fallback
        self.up_soft[self.n_eq + self.r_lim:] = np.inf
        self.daqp_soft = None
        self.proxqp_soft = None


class TorqueQp:
    """Build once per robot; ``solve(q, v, stance, targets)`` per tick -> (tau, vdot, f, ok)."""

    def __init__(self, humanoid, settings: Optional[TorqueQpSettings] = None):
        self.h = humanoid
        self.s = settings or TorqueQpSettings()
        if self.s.solver not in SOLVERS:
            raise ValueError(f"TorqueQpSettings.solver: must be one of {SOLVERS}, got {self.s.solver!r}")
        if not self.s.max_iter >= 1:
            raise ValueError(f"TorqueQpSettings.max_iter: must be >= 1, got {self.s.max_iter}")
        if not self.s.eps_abs > 0.0:
            raise ValueError(f"TorqueQpSettings.eps_abs: must be > 0, got {self.s.eps_abs}")
        if not (0.0 <= self.s.w_contact_soft < np.inf):
            raise ValueError(f"TorqueQpSettings.w_contact_soft: must be in [0, inf), got {self.s.w_contact_soft}")
        if not (0.0 <= self.s.joint_limit_horizon <= 1.0):
            raise ValueError("TorqueQpSettings.joint_limit_horizon: must be in [0, 1] s, got "
                             f"{self.s.joint_limit_horizon}")
        if self.s.solver == "daqp":
            try:
                import daqp  # noqa: F401
            except ImportError as exc:
                raise ImportError("TorqueQpSettings.solver = 'daqp' needs the daqp package "
                                  "(pip install daqp, or the [fullbody] extra)") from exc
        else:
            import proxsuite  # noqa: F401
        self.nv = nv = humanoid.nv
        self.na = nv - 6
        self.npts = [len(p) for p in humanoid.sole_points]
        self.foff = [0, 3 * self.npts[0], 3 * sum(self.npts)]
        self.nf = 3 * sum(self.npts)
        self.n = nv + self.nf
        self.cold_solves = 0
        self.soft_solves = 0       # ticks solved by the fallback QP (soft stance-sole rows)
        self.status = "ok"         # of the last solve: "ok", "soft" (fallback) or "failed" (last torques kept)
        self.f_max = self.s.f_max if self.s.f_max is not None else 2.0 * humanoid.mass * 9.81
        self._problems = {}
        self._stance = None
        # kinematics, refreshed every tick in place
        self.Jc = np.zeros((self.nf, nv))   # contact point Jacobians (world, linear), all points
        self.M = np.zeros((nv, nv))
        self.nle = np.zeros(nv)
        self.Ag = np.zeros((6, nv))
        self.dAg_v = np.zeros(6)
        self.J_feet = [np.zeros((6, nv)), np.zeros((6, nv))]
        self.drift_feet = [np.zeros(6), np.zeros(6)]
        self.J_torso = np.zeros((3, nv))
        self.drift_torso = np.zeros(3)
        self.J_root = np.zeros((3, nv))     # root link (pelvis) angular rows (world x, y, z)
        self.drift_root = np.zeros(3)
        self._Xs = np.zeros((6, 6))
        self._gravity_wrench = np.array([0.0, 0.0, -humanoid.mass * 9.81, 0.0, 0.0, 0.0])
        self._skews = [np.zeros((n, 3, 3)) for n in self.npts]
        # stacked task rows (sqrt-weighted): com 3, angular 3, torso 3, swing feet 6 + 6, pelvis 3
        self._Jt = np.zeros((24, nv))
        self._rt = np.zeros(24)
        self._Hvv = np.zeros((nv, nv))
        self._nJcT = np.zeros((nv, self.nf))
        self._sqrt_w = tuple(float(np.sqrt(w)) for w in (self.s.w_com, self.s.w_angular, self.s.w_torso, self.s.w_foot,
                                                         self.s.w_pelvis))
        self.last_tau = np.zeros(self.na)
        self.last_f = np.zeros(self.nf)
        self.last_vdot = np.zeros(nv)
        self._tau = np.zeros(self.na)
        self._lim_lo = np.zeros(self.na)
        self._lim_up = np.zeros(self.na)

    # -- kinematics --------------------------------------------------------------------------------
    def _kinematics(self, q, v):
        import pinocchio as pin

        h, pm, pd = self.h, self.h.pin_model, self.h.pin_data
        nv = self.nv
        # one pass: placements, velocities, the drift accelerations (vdot = 0), joint Jacobians,
        # M (full, symmetric), h, COM -- into pin_data, nothing returned (no array allocated)
        pin.computeAllTerms(pm, pd, q, v)
        pin.updateFramePlacements(pm, pd)
        M = self.M
        M[:] = pd.M
        self.nle[:] = pd.nle
        # centroidal map and its drift from the base rows of M and h (module docstring)
        com = pd.com[0]
        base = pd.oMi[1]
        R = base.rotation
        r = base.translation - com
        Xs = self._Xs
        Xs[:3, :3] = R
        Xs[3:, 3:] = R
        Xs[3:, :3] = skew(r) @ R
        np.matmul(Xs, M[:6], out=self.Ag)
        np.matmul(Xs, self.nle[:6], out=self.dAg_v)
        self.dAg_v += self._gravity_wrench
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for side, fid in enumerate(h.foot_frames):
            J = self.J_feet[side]
            J[:] = pin.getFrameJacobian(pm, pd, fid, lwa)
            a = pin.getFrameClassicalAcceleration(pm, pd, fid, lwa)
            dr = self.drift_feet[side]
            dr[:3], dr[3:] = a.linear, a.angular
            # point Jacobians J_lin - [R p]x J_ang, all points of the sole at once
            rp = h.sole_points[side] @ pd.oMf[fid].rotation.T
            S = self._skews[side]
            S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -rp[:, 2], rp[:, 1], -rp[:, 0]
            S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = rp[:, 2], -rp[:, 1], rp[:, 0]
            Jc = self.Jc[self.foff[side]:self.foff[side + 1]].reshape(-1, 3, nv)
            np.matmul(S, J[3:], out=Jc)
            for Jk in Jc:  # per point (a broadcast over the points would buffer)
                np.subtract(J[:3], Jk, out=Jk)
        self.J_torso[:] = pin.getFrameJacobian(pm, pd, h.torso_frame, lwa)[3:]
        self.drift_torso[:] = pin.getFrameClassicalAcceleration(pm, pd, h.torso_frame, lwa).angular
        self.J_root[:] = pin.getFrameJacobian(pm, pd, h.root_frame, lwa)[3:6]
        self.drift_root[:] = pin.getFrameClassicalAcceleration(pm, pd, h.root_frame, lwa).angular

    def _problem(self, stance) -> _Problem:
        p = self._problems.get(stance)
        if p is None:
            p = self._problems[stance] = _Problem(self, stance)
        return p

    # -- one tick ----------------------------------------------------------------------------------
    def solve(self, q: np.ndarray, v: np.ndarray, stance: Sequence[bool], t: QpTargets):
        """One QP. ``stance[side]``: that foot is in contact. Returns (tau [na], vdot [nv], f [nf], ok)."""
        s, nv = self.s, self.nv
        stance = (bool(stance[0]), bool(stance[1]))
        self._kinematics(q, v)
        P = self._problem(stance)
        # tasks: stacked rows sqrt(w) (J vdot - rhs), H_vv = Jt^T Jt, g_v = -Jt^T rt
        Jt, rt = self._Jt, self._rt
        m = self.h.mass
        wc, wa, wt, wf, wp = self._sqrt_w
        np.multiply(self.Ag[:3], wc / m, out=Jt[0:3])
        rt[0:3] = wc * (t.com_accel - self.dAg_v[:3] / m)
        np.multiply(self.Ag[3:], wa, out=Jt[3:6])
        rt[3:6] = wa * (t.angular_momentum_rate - self.dAg_v[3:])
        np.multiply(self.J_torso, wt, out=Jt[6:9])
        rt[6:9] = wt * (t.torso_angular_accel - self.drift_torso)
        for side in (0, 1):
            rows = slice(9 + 6 * side, 15 + 6 * side)
            acc = t.swing_accel[side]
            if not stance[side] and acc is not None:
                np.multiply(self.J_feet[side], wf, out=Jt[rows])
                rt[rows] = wf * (acc - self.drift_feet[side])
            else:
                Jt[rows] = 0.0
                rt[rows] = 0.0
        Jt[21:24] = 0.0
        rt[21:24] = 0.0
        if t.pelvis_angular_accel is not None:  # roll, pitch (and yaw when given)
            k = len(t.pelvis_angular_accel)
            np.multiply(self.J_root[:k], wp, out=Jt[21:21 + k])
            rt[21:21 + k] = wp * (t.pelvis_angular_accel - self.drift_root[:k])
        H, g = P.H, P.g
        np.matmul(Jt.T, Jt, out=self._Hvv)  # (a contiguous out: numpy buffers a strided one)
        H[:nv, :nv] = self._Hvv
        np.matmul(Jt.T, rt, out=g[:nv])
        np.negative(g[:nv], out=g[:nv])
        g[6:nv] -= s.w_posture * t.posture_accel
        P.H_diag_v += P.reg_v
        # equalities: base dynamics, stance feet
        nJ = self._nJcT
        nJ[:] = self.Jc.T             # -J_c^T, contiguous (assigning the transposed view, then negating
        np.negative(nJ, out=nJ)       # in place: a ufunc reading the transposed view would buffer 8-12 KB)
        nJcT = nJ[:, P.frows]         # (nv, nf of this problem)
        A, b = P.A, P.b
        A[:6, :nv] = self.M[:6]
        A[:6, nv:] = nJcT[:6]
        np.negative(self.nle[:6], out=b[:6])
        for i, side in enumerate(P.sides):
            r = 6 + 6 * i
            A[r:r + 6, :nv] = self.J_feet[side]
            b[r:r + 6] = -self.drift_feet[side] - s.contact_kv * (self.J_feet[side] @ v)
        P.up[:P.n_eq] = b
        # inequalities: torque limits (the friction and normal-force rows are constant)
        r0 = P.r_tau
        C = P.C
        r1 = r0 + self.na
        C[r0:r1, :nv] = self.M[6:]
        C[r0:r1, nv:] = nJcT[6:]
        np.subtract(-self.h.tau_max, self.nle[6:], out=P.l[r0:r1])
        np.subtract(self.h.tau_max, self.nle[6:], out=P.u[r0:r1])
        if P.n_lim:  # joint limits: 2 (q_lim - q - v T) / T^2
            T = s.joint_limit_horizon
            lo, up = self._lim_lo, self._lim_up
            np.multiply(v[6:], T, out=lo)
            lo += q[7:]
            np.subtract(self.h.q_upper, lo, out=up)
            np.subtract(self.h.q_lower, lo, out=lo)
            lo *= 2.0 / T ** 2
            up *= 2.0 / T ** 2
            P.l[r1:] = lo
            P.u[r1:] = up
        switched = stance != self._stance
        self._stance = stance
        x = self._solve_daqp(P, switched) if s.solver == "daqp" else self._solve_proxqp(P, switched)
        self.status = "ok"
        if x is None and s.w_contact_soft > 0.0:
            x = self._solve_soft(P)
            self.status = "soft"
            self.soft_solves += int(x is not None)
        ok = x is not None
        if not ok:
            self.status = "failed"
        if ok:
            vdot, fp = x[:nv], x[nv:]
            tau = self._tau
            np.matmul(self.M[6:], vdot, out=tau)
            tau += self.nle[6:]
            tau += nJcT[6:] @ fp
            self.last_tau[:] = tau
            self.last_vdot[:] = vdot
            self.last_f[:] = 0.0
            self.last_f[P.frows] = fp
        return np.clip(self.last_tau, -self.h.tau_max, self.h.tau_max), self.last_vdot, self.last_f, ok

    def _solve_daqp(self, P: _Problem, switched: bool):
        import daqp

        for attempt in (0, 1):
            cold = switched or attempt == 1 or P.daqp is None
            if P.daqp is None:
                P.daqp = daqp.Model()
                P.daqp.settings = {"primal_tol": self.s.eps_abs, "iter_limit": 10 * self.s.max_iter}
                P.daqp.setup(P.H, P.g, P.A_all, P.up, P.lo, P.sense)
            elif cold:  # the sense flags given again: no working set from an earlier solve
                P.daqp.update(H=P.H, f=P.g, A=P.A_all, bupper=P.up, blower=P.lo, sense=P.sense)
            else:       # warm: DAQP starts from the last solve's working set
                P.daqp.update(H=P.H, f=P.g, A=P.A_all, bupper=P.up, blower=P.lo)
            self.cold_solves += int(cold)
            x, _, flag, _ = P.daqp.solve()
            if flag == 1 and np.all(np.isfinite(x)):
                return x
            if cold:
                break
        return None

    def _solve_proxqp(self, P: _Problem, switched: bool):
        import proxsuite

        guess = proxsuite.proxqp.InitialGuess
        if P.proxqp is None:
            qp = P.proxqp = proxsuite.proxqp.dense.QP(P.n, P.n_eq, P.n_in)
            qp.settings.eps_abs = self.s.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.s.max_iter
            qp.settings.verbose = False
        qp = P.proxqp

        def cold():
            qp.settings.initial_guess = guess.NO_INITIAL_GUESS
            qp.init(P.H, P.g, P.A, P.b, P.C, P.l, P.u)
            qp.solve()
            qp.settings.initial_guess = guess.WARM_START_WITH_PREVIOUS_RESULT
            self.cold_solves += 1

        if switched or not P.proxqp_warm:
            cold()
        else:
            qp.update(P.H, P.g, P.A, P.b, P.C, P.l, P.u)
            qp.solve()
            if not self._proxqp_solved(qp):
                cold()
        P.proxqp_warm = self._proxqp_solved(qp)
        return qp.results.x if P.proxqp_warm else None

    def _solve_soft(self, P: _Problem):
        """The fallback QP (module docstring): the stance-sole rows 6..n_eq of P in the cost with weight
        w_contact_soft, everything else of P hard. Solved cold (it is rare)."""
        w = self.s.w_contact_soft
        Af, bf = P.A[6:], P.b[6:]
        np.matmul(Af.T, Af, out=P.H_soft)
        P.H_soft *= w
        P.H_soft += P.H
        np.matmul(Af.T, bf, out=P.g_soft)
        P.g_soft *= -w
        P.g_soft += P.g
        P.lo_soft[:6] = P.lo[:6]
        P.up_soft[:6] = P.up[:6]
        e = P.n_eq + P.r_lim  # the joint-limit rows stay out (infinite bounds)
        P.lo_soft[P.n_eq:e] = P.lo[P.n_eq:e]
        P.up_soft[P.n_eq:e] = P.up[P.n_eq:e]
        if self.s.solver == "daqp":
            import daqp

            if P.daqp_soft is None:
                P.daqp_soft = daqp.Model()
                P.daqp_soft.settings = {"primal_tol": self.s.eps_abs, "iter_limit": 10 * self.s.max_iter}
                P.daqp_soft.setup(P.H_soft, P.g_soft, P.A_all, P.up_soft, P.lo_soft, P.sense_soft)
            else:
                P.daqp_soft.update(H=P.H_soft, f=P.g_soft, A=P.A_all, bupper=P.up_soft, blower=P.lo_soft,
                                   sense=P.sense_soft)
            x, _, flag, _ = P.daqp_soft.solve()
            return x if flag == 1 and np.all(np.isfinite(x)) else None
        import proxsuite

        if P.proxqp_soft is None:
            qp = P.proxqp_soft = proxsuite.proxqp.dense.QP(P.n, 6, P.n_in)
            # measured on recorded G1 ticks: at 1e-9 ProxQP does not converge with the 1e6-weighted rows
            # in the cost (max_iter), at 1e-6 it does (in 40-80 iterations) to DAQP's forces
            qp.settings.eps_abs = max(self.s.eps_abs, 1e-6)
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.s.max_iter
            qp.settings.verbose = False
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        qp = P.proxqp_soft
        qp.init(P.H_soft, P.g_soft, P.A[:6], P.b[:6], P.C, P.lo_soft[P.n_eq:], P.up_soft[P.n_eq:])
        qp.solve()
        return qp.results.x if self._proxqp_solved(qp) else None

    @staticmethod
    def _proxqp_solved(qp) -> bool:
        return bool(np.all(np.isfinite(qp.results.x))) and str(qp.results.info.status).endswith("SOLVED")

    def dynamics_residual(self, vdot: np.ndarray, f: np.ndarray, tau: np.ndarray) -> float:
        """max |M vdot + h - S^T tau - J_c^T f| of the last tick's model."""
        r = self.M @ vdot + self.nle - self.Jc.T @ f
        r[6:] -= tau
        return float(np.max(np.abs(r)))
