"""Real humanoids from example-robot-data (dcmpc.fullbody.humanoid_model, robot_parameters): the MuJoCo
and Pinocchio models are the same robot, the derived LIPFM parameters follow from the model, the CLI
prints them. Skipped without mujoco, pin or example-robot-data."""
import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="mujoco not installed (pip install '.[fullbody]')")
pin = pytest.importorskip("pinocchio", reason="pin not installed (pip install '.[fullbody]')")
try:
    from dcmpc.fullbody.humanoids import robots_folder

    robots_folder()
except ImportError:
    pytest.skip("example-robot-data not installed (pip install '.[fullbody]')", allow_module_level=True)

from dcmpc.fullbody.humanoid_model import Humanoid  # noqa: E402
from dcmpc.fullbody.robot_parameters import GRAVITY, robot_parameters  # noqa: E402

from conftest import run_cli  # noqa: E402


@pytest.fixture(scope="module", params=["g1", "talos"])
def humanoid(request):
    return Humanoid(request.param)


def test_mujoco_and_pinocchio_are_the_same_robot(humanoid):
    h = humanoid
    assert h.model.nu == h.nv - 6  # one torque motor per joint
    np.testing.assert_allclose(h.model.actuator_ctrlrange[h.mj_act, 1], h.tau_max)
    assert np.all(h.tau_max > 0)
    q = h.standing_configuration()
    v = np.random.default_rng(1).standard_normal(h.nv) * 0.3
    h.set_mujoco_state(q, v)
    mujoco.mj_forward(h.model, h.data)
    qq, vv = h.pin_state()
    np.testing.assert_allclose(qq, q, atol=1e-12)
    np.testing.assert_allclose(vv, v, atol=1e-12)
    M = pin.crba(h.pin_model, h.pin_data, qq)
    M = np.triu(M) + np.triu(M, 1).T
    Mmj = np.zeros((h.nv, h.nv))
    try:
        mujoco.mj_fullM(h.model, h.data, Mmj)
    except TypeError:  # mujoco < 4.1: (model, dst, qM)
        mujoco.mj_fullM(h.model, Mmj, h.data.qM)
    perm = np.r_[0:6, h.mj_dadr]
    T = np.eye(h.nv)
    T[:3, :3] = h.rotation_matrix(h.data.qpos[3:7])  # MuJoCo's base linear velocity is in the world frame
    np.testing.assert_allclose(T.T @ Mmj[np.ix_(perm, perm)] @ T, M, atol=1e-9)
    np.testing.assert_allclose(pin.centerOfMass(h.pin_model, h.pin_data, qq), h.data.subtree_com[1], atol=1e-9)
    assert abs(h.model.body_subtreemass[1] - h.mass) < 1e-9
    # standing on the soles: the sole points touch z = 0, nothing else does
    pin.framesForwardKinematics(h.pin_model, h.pin_data, q)
    z = [h.pin_data.oMf[f].act(p)[2] for f, pts in zip(h.foot_frames, h.sole_points) for p in pts]
    assert min(z) == pytest.approx(0.0, abs=1e-12) and max(z) < 0.01
    assert len(h.sole_points[0]) == 4 and len(h.sole_points[1]) == 4


def test_g1_lipfm_parameters_follow_from_the_model():
    p = robot_parameters("g1")
    assert p.mass == pytest.approx(33.34, abs=0.01)  # the URDF's link masses
    assert 0.6 < p.com_height < 0.7  # bent knees: below the 0.70 m of straight legs
    # the ankle pitch holds 35 N m: CoP at most 35 / (m g) ahead of the ankle, short of the toe
    assert p.ankle_zmp_x == pytest.approx(35.0 / (p.mass * GRAVITY))
    assert p.zmp_x[1] == pytest.approx(p.ankle_zmp_x) and p.zmp_x[1] < p.sole_x[1]
    assert p.zmp_x[0] == pytest.approx(p.sole_x[0])  # behind the ankle the heel is the bound
    assert p.zmp_centre[0] > 0.01  # asymmetric about the ankle
    assert p.foot_width == pytest.approx(0.05, abs=1e-9)  # the narrow sole (inscribed in the contact points)
    assert p.inertia_pitch > 0.1 and p.inertia_roll > 0.1 and p.lateral_hip_strategy


def test_talos_has_no_lateral_hip_strategy():
    p = robot_parameters("talos")
    assert p.inertia_roll == 0.0 and not p.lateral_hip_strategy  # the waist has no roll joint
    assert p.foot_length == pytest.approx(0.204, abs=0.002) and p.foot_width == pytest.approx(0.124, abs=0.002)


def test_lipfm_walks_with_the_derived_parameters():
    import dcmpc

    p = robot_parameters("g1")
    r = dcmpc.simulate(None, {**p.overrides(), "controller.type": "nmpc", "gait.number_of_steps": 4,
                              "push.force": [0.0, 0.0]})
    assert r.summary()["recovered"]


def test_cli_robot_prints_the_parameters():
    out = run_cli("fullbody", "robot", "--robot", "g1")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["parameters"]["robot"] == "g1" and d["overrides"]["robot.foot_width"] == pytest.approx(0.05)
    bad = run_cli("fullbody", "robot", "--robot", "asimo")
    assert bad.returncode == 2 and "--robot" in bad.stderr


def test_lipfm_max_push_with_the_robot_parameters():
    g1 = run_cli("max-push", "--robot", "g1", "--push-step", "2", "--resolution", "40", "--no-monotone-check",
                 "--quiet", timeout=300)
    assert g1.returncode == 0, g1.stderr
    own = run_cli("max-push", "--push-step", "2", "--resolution", "40", "--no-monotone-check", "--quiet", timeout=300)
    assert own.returncode == 0, own.stderr
    d_g1, d_own = json.loads(g1.stdout), json.loads(own.stdout)
    assert d_g1["robot"] == "g1" and d_own["robot"] == "gazelle-like"
    assert 0 < d_g1["max_force_N"] != d_own["max_force_N"]  # a lighter robot with a shorter foot


def test_g1_torso_limits_keep_a_share_of_the_waist_range_and_its_gravity_torque():
    from dcmpc.fullbody.robot_parameters import TORSO_RANGE_SHARE

    p = robot_parameters("g1")
    h = Humanoid("g1")
    q0 = h.standing_configuration()
    for k, joint in enumerate(("waist_roll_joint", "waist_pitch_joint")):
        i = h.pin_joint_names.index(joint)
        assert p.torso_angle_max[k] == pytest.approx(TORSO_RANGE_SHARE * (h.q_upper[i] - h.q_posture[i]))
        assert p.torso_angle_min[k] == pytest.approx(TORSO_RANGE_SHARE * (h.q_lower[i] - h.q_posture[i]))
        # the acceleration the waist torque gives after holding the upper body at either end (RNEA, v = a = 0)
        hold = 0.0
        for end in (p.torso_angle_min[k], p.torso_angle_max[k]):
            q = q0.copy()
            q[7 + i] += end
            hold = max(hold, abs(pin.rnea(h.pin_model, h.pin_model.createData(), q, np.zeros(h.nv),
                                          np.zeros(h.nv))[h.dof_index[joint]]))
        inertia = (p.inertia_roll, p.inertia_pitch)[k]
        assert 1.0 < hold < h.tau_max[i]  # the upper body's weight takes a visible part of the torque
        assert p.torso_accel_max[k] == pytest.approx((h.tau_max[i] - hold) / inertia, rel=1e-9)
