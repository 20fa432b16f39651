"""The whole-body torque QP (dcmpc.fullbody.torque_qp) on G1: its solution satisfies the
floating-base dynamics and the contact constraints; a standing G1 holds a pelvis push of 80 % of
the LIPFM capture limit (ankle + hip, no step). Skipped without mujoco, pin or example-robot-data."""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="mujoco not installed (pip install '.[fullbody]')")
pin = pytest.importorskip("pinocchio", reason="pin not installed (pip install '.[fullbody]')")
pytest.importorskip("proxsuite", reason="proxsuite not installed (pip install '.[fullbody]')")
try:
    from dcmpc.fullbody.humanoids import robots_folder

    robots_folder()
except ImportError:
    pytest.skip("example-robot-data not installed (pip install '.[fullbody]')", allow_module_level=True)

from dcmpc.fullbody.capture import standing_capture_limit  # noqa: E402
from dcmpc.fullbody.humanoid_model import Humanoid  # noqa: E402
from dcmpc.fullbody.humanoid_stand import stand, standing_capture_limit_of  # noqa: E402
from dcmpc.fullbody.robot_parameters import robot_parameters  # noqa: E402
from dcmpc.fullbody.torque_qp import QpTargets, TorqueQp, TorqueQpSettings  # noqa: E402


@pytest.fixture(scope="module")
def g1():
    return Humanoid("g1")


def _random_tick(h, seed=7):
    rng = np.random.default_rng(seed)
    q = h.standing_configuration()
    q[7:] += rng.uniform(-0.05, 0.05, h.nv - 6)
    v = rng.standard_normal(h.nv) * 0.2
    targets = QpTargets(com_accel=np.array([0.3, -0.2, 0.1]), angular_momentum_rate=np.array([1.0, -2.0, 0.0]),
                        torso_angular_accel=np.zeros(3), posture_accel=-10.0 * v[6:],
                        swing_accel=(None, np.r_[0.5, 0.0, 1.0, 0.0, 0.0, 0.0]))
    return q, v, targets


@pytest.mark.parametrize("solver", ["daqp", "proxqp"])
@pytest.mark.parametrize("stance", [(True, True), (True, False)])
def test_qp_solution_satisfies_dynamics_and_contacts(g1, stance, solver):
    h = g1
    q, v, targets = _random_tick(h)
    qp = TorqueQp(h, TorqueQpSettings(solver=solver))
    tau, vdot, f, ok = qp.solve(q, v, stance, targets)
    assert ok
    # an independent check of the dynamics with Pinocchio's RNEA: M vdot + h = S^T tau + J_c^T f
    rnea = pin.rnea(h.pin_model, h.pin_model.createData(), q, v, vdot)
    residual = rnea - qp.Jc.T @ f
    residual[6:] -= tau
    assert np.max(np.abs(residual)) < 1e-8
    assert qp.dynamics_residual(vdot, f, tau) < 1e-8
    assert np.all(np.abs(tau) <= h.tau_max + 1e-9)
    fx, fy, fz = f[0::3], f[1::3], f[2::3]
    mu = qp.s.mu
    assert np.all(fz >= -1e-8)
    assert np.all(np.abs(fx) <= mu * fz + 1e-8) and np.all(np.abs(fy) <= mu * fz + 1e-8)
    npts = len(h.sole_points[0])
    for side in (0, 1):
        fs = f[3 * npts * side: 3 * npts * (side + 1)]
        if stance[side]:  # the stance sole does not accelerate (beyond the velocity damping)
            a = qp.J_feet[side] @ vdot + qp.drift_feet[side] + qp.s.contact_kv * (qp.J_feet[side] @ v)
            assert np.max(np.abs(a)) < 1e-6
            pts = np.array([qp.h.pin_data.oMf[h.foot_frames[side]].act(p) for p in h.sole_points[side]])
            fzs = fs[2::3]
            assert fzs.sum() > 1.0
            cop = fzs @ pts[:, :2] / fzs.sum()  # the sole's centre of pressure lies within its contact points
            assert np.all(cop >= pts[:, :2].min(axis=0) - 1e-9) and np.all(cop <= pts[:, :2].max(axis=0) + 1e-9)
        else:
            assert np.max(np.abs(fs)) < 1e-8  # no force on a swing foot
    # the total vertical force carries the robot's weight plus its COM acceleration
    com_acc = (qp.Ag[:3] @ vdot + qp.dAg_v[:3]) / h.mass
    assert fz.sum() == pytest.approx(h.mass * (9.81 + com_acc[2]), rel=1e-6)


@pytest.mark.parametrize("stance", [(True, True), (False, True)])
def test_daqp_and_proxqp_find_the_same_optimum(g1, stance):
    # the two solvers on the same problem, several ticks in a row (warm starts): the same vdot and
    # forces to well below what the walk can feel (1e-9 s^-2 and N after 1e-6 relative scaling)
    h = g1
    a, b = TorqueQp(h, TorqueQpSettings(solver="daqp")), TorqueQp(h, TorqueQpSettings(solver="proxqp"))
    for seed in (1, 2, 3):
        q, v, targets = _random_tick(h, seed)
        ta, va, fa, oka = a.solve(q, v, stance, targets)
        ta, va, fa = ta.copy(), va.copy(), fa.copy()
        tb, vb, fb, okb = b.solve(q, v, stance, targets)
        assert oka and okb
        assert np.max(np.abs(va - vb)) < 1e-5 * max(1.0, np.max(np.abs(vb)))
        assert np.max(np.abs(fa - fb)) < 1e-5 * max(1.0, np.max(np.abs(fb)))
        assert np.max(np.abs(ta - tb)) < 1e-5 * max(1.0, np.max(np.abs(tb)))
        swing = [s for s in (0, 1) if not stance[s]]
        npts = len(h.sole_points[0])
        for s in swing:
            assert not np.any(fa[3 * npts * s: 3 * npts * (s + 1)])  # a swing foot's forces are exactly 0


def test_centroidal_map_from_the_inertia_matches_pinocchio(g1):
    # A_g = X_G* M[:6] and Adot_g v = X_G* h[:6] + (m g, 0) (torque_qp's docstring) against Pinocchio's
    # own centroidal map and its time variation
    h = g1
    q, v, targets = _random_tick(h, 11)
    qp = TorqueQp(h)
    qp.solve(q, v, (True, True), targets)
    data = h.pin_model.createData()
    pin.computeCentroidalMapTimeVariation(h.pin_model, data, q, v)
    assert np.max(np.abs(qp.Ag - data.Ag)) < 1e-9 * max(1.0, np.max(np.abs(data.Ag)))
    assert np.max(np.abs(qp.dAg_v - data.dAg @ v)) < 1e-8 * max(1.0, np.max(np.abs(data.dAg @ v)))


def test_qp_settings_are_checked(g1):
    with pytest.raises(ValueError, match="solver"):
        TorqueQp(g1, TorqueQpSettings(solver="osqp"))
    with pytest.raises(ValueError, match="max_iter"):
        TorqueQp(g1, TorqueQpSettings(max_iter=0))


def test_capture_limit_lp_matches_the_ankle_only_closed_form():
    m, z, hi, T = 33.0, 0.67, 0.08, 0.05
    w = np.sqrt(9.81 / z)
    E = np.exp(w * T)
    closed = m * w * w * hi * E / (E - 1.0)  # ZMP at the bound from t = 0, DCM reaches it at the end
    assert standing_capture_limit(m, z, 0.0, -0.1, hi, 0.0, 0.0, 0.0, 1.0, T) == pytest.approx(closed, rel=1e-6)
    with_hip = standing_capture_limit(m, z, 1.0, -0.1, hi, 40.0, -0.5, 0.5, 30.0, T)
    assert with_hip > 1.05 * closed


def test_standing_g1_holds_80_percent_of_the_capture_limit(g1):
    p = robot_parameters("g1")
    limit = standing_capture_limit_of(g1, p, axis=0)
    assert 150.0 < limit < 400.0
    s = stand(g1, push_force=(0.8 * limit, 0.0), push_start=0.2, push_duration=0.05, t_end=1.5, check_every=20)
    assert not s["fell"], s["fall_reason"]
    assert s["qp_failures"] == 0 and s["max_dynamics_residual"] < 1e-8
    assert s["max_dcm_error_m"] > 0.03  # the push did move it
    assert np.hypot(*(np.array(s["final_com"][:2]) - s["com_ref"][:2])) < 0.03  # and it came back


@pytest.mark.parametrize("stance", [(True, True), (True, False)])
def test_a_tick_allocates_no_large_array(g1, stance):
    # after the first tick of a stance combination, the peak of a tick's transient numpy/Python
    # allocations (tracemalloc) stays below 8 KB: no array of the size of the inertia matrix (35 x 35:
    # 9.8 KB) or the Hessian (59 x 59: 28 KB) is made per tick (measured 3.3-3.5 KB: Pinocchio's
    # frame Jacobian copies, the solver's solution and multipliers; the ProxQP version with the
    # per-tick copies it replaced: 41 KB)
    import tracemalloc

    h = g1
    q, v, targets = _random_tick(h, 5)
    qp = TorqueQp(h)
    for _ in range(3):
        qp.solve(q, v, stance, targets)
    tracemalloc.start()
    try:
        worst = 0
        for k in range(20):
            q[7:] += 1e-4  # a new state each tick
            before, _ = tracemalloc.get_traced_memory()
            tracemalloc.reset_peak()
            _, _, _, ok = qp.solve(q, v, stance, targets)
            _, peak = tracemalloc.get_traced_memory()
            assert ok
            worst = max(worst, peak - before)
    finally:
        tracemalloc.stop()
    assert worst < 8 * 1024, worst


def test_pelvis_task_tilts_the_root_link_as_asked(g1):
    """The root link's roll/pitch task (humanoid_walk keeps the pelvis upright with it): with a target
    the QP's root angular acceleration moves to it, without one it is free."""
    h = g1
    q = h.standing_configuration()
    v = np.zeros(h.nv)
    target = np.array([2.0, -1.5])  # rad/s^2 about world x, y
    base = dict(com_accel=np.zeros(3), angular_momentum_rate=np.zeros(3), torso_angular_accel=np.zeros(3),
                posture_accel=np.zeros(h.nv - 6))
    err = []
    for pelvis in (None, target):
        qp = TorqueQp(h)
        tau, vdot, f, ok = qp.solve(q, v, (True, True), QpTargets(**base, pelvis_angular_accel=pelvis))
        assert ok and qp.dynamics_residual(vdot, f, tau) < 1e-8
        err.append(np.linalg.norm(qp.J_root[:2] @ vdot + qp.drift_root[:2] - target))
    assert err[1] < 0.1 * np.linalg.norm(target) < err[0]


def _recorded_infeasible_tick(h):
    """A G1 state of a pushed walk whose QP is infeasible: the stance sole's acceleration rows conflict
    with f_z >= 0 and the torque limits (tests/python/data/g1_infeasible_tick.json)."""
    import json
    import pathlib

    d = json.loads((pathlib.Path(__file__).parent / "data" / "g1_infeasible_tick.json").read_text())
    targets = QpTargets(com_accel=np.zeros(3), angular_momentum_rate=np.zeros(3), torso_angular_accel=np.zeros(3),
                        posture_accel=np.zeros(h.nv - 6))
    return np.array(d["q"]), np.array(d["v"]), tuple(d["stance"]), targets


@pytest.mark.parametrize("solver", ["daqp", "proxqp"])
def test_fallback_qp_solves_a_recorded_infeasible_tick(g1, solver):
    """Without the fallback the recorded tick fails (the last torques would be kept); with it the QP
    with the stance-sole rows in the cost is solved: the floating-base dynamics, the torque limits, the
    unilateral forces and the friction pyramid still hold, the swing foot carries nothing."""
    h = g1
    q, v, stance, targets = _recorded_infeasible_tick(h)
    hard = TorqueQp(h, TorqueQpSettings(solver=solver, w_contact_soft=0.0))
    assert not hard.solve(q, v, stance, targets)[3] and hard.status == "failed"
    qp = TorqueQp(h, TorqueQpSettings(solver=solver))
    tau, vdot, f, ok = qp.solve(q, v, stance, targets)
    assert ok and qp.status == "soft" and qp.soft_solves == 1
    tol = 1e-8 if solver == "daqp" else 1e-5  # ProxQP solves the fallback to 1e-6 (torque_qp.py)
    rnea = pin.rnea(h.pin_model, h.pin_model.createData(), q, v, vdot)
    residual = rnea - qp.Jc.T @ f
    residual[6:] -= tau
    assert np.max(np.abs(residual)) < tol
    assert np.all(np.abs(tau) <= h.tau_max + 1e-9)
    fx, fy, fz = f[0::3], f[1::3], f[2::3]
    assert np.all(fz >= -1e-6) and fz.sum() > 0.0
    assert np.all(np.abs(fx) <= qp.s.mu * fz + 1e-6) and np.all(np.abs(fy) <= qp.s.mu * fz + 1e-6)
    swing = 0 if not stance[0] else 1
    assert not stance[swing]
    n = len(h.sole_points[0])
    assert np.all(f[3 * n * swing:3 * n * (swing + 1)] == 0.0)
    # a feasible tick right after is solved by the hard QP again
    q2, v2, targets2 = _random_tick(h)
    assert qp.solve(q2, v2, (True, True), targets2)[3] and qp.status == "ok"


def test_fallback_weight_is_checked(g1):
    with pytest.raises(ValueError, match="w_contact_soft"):
        TorqueQp(g1, TorqueQpSettings(w_contact_soft=-1.0))
