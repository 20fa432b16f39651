"""Full-body walk on the MuJoCo biped (dcmpc.fullbody): the model, the leg IK, a short headless
walk with the NMPC, fall detection, the CLI's input errors. Skipped without mujoco."""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="mujoco not installed (pip install '.[fullbody]' or '.[test]')")

from dcmpc.fullbody.ik import leg_ik  # noqa: E402
from dcmpc.fullbody.model import Biped  # noqa: E402
from dcmpc.fullbody.simulate import FullBodySettings, model_xml, simulate_fullbody  # noqa: E402

from conftest import run_cli  # noqa: E402

SHORT = {"controller.type": "nmpc", "gait.number_of_steps": 2, "push.force": [0.0, 0.0]}


def test_model_matches_the_lipfm_robot():
    b = Biped()
    assert b.mass == pytest.approx(44.0, abs=0.1)
    assert b.foot_size == pytest.approx((0.18, 0.13))
    assert b.model.nu == 14  # 2 waist + 2 x 6 leg servos
    assert np.all(b.model.actuator_forcerange[:, 1] > 0)  # torque limits set


def test_leg_ik_reaches_random_targets():
    b = Biped()
    m, d = b.model, b.data
    rng = np.random.default_rng(3)
    q = np.zeros(6)
    for _ in range(20):
        d.qpos[:3] = (rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05), rng.uniform(0.72, 0.8))
        d.qpos[3:7] = (1, 0, 0, 0)
        for side in "lr":
            hip = d.qpos[:3] + b.hip_offset[side]
            sole = np.array([rng.uniform(-0.15, 0.15), hip[1] + rng.uniform(-0.03, 0.03), rng.uniform(0.0, 0.1)])
            ankle = sole + (0, 0, b.ankle_height)
            leg_ik(hip, np.eye(3), ankle, np.eye(3), b.thigh, b.shank, q)
            d.qpos[b.leg_qpos[side]] = q
            mujoco.mj_kinematics(m, d)
            np.testing.assert_allclose(d.xpos[b.feet[side]], ankle, atol=1e-9)
            np.testing.assert_allclose(d.xmat[b.feet[side]].reshape(3, 3), np.eye(3), atol=1e-9)


@pytest.fixture(scope="module")
def short_walk():
    return simulate_fullbody(None, SHORT)


def test_short_fullbody_walk_with_nmpc_finishes_upright(short_walk):
    s = short_walk.core_summary
    assert s["recovered"] is True and s["fell"] is False and s["fall_reason"] is None
    assert s["phase_start_times_s"] == pytest.approx(short_walk.nominal_phase_start_times[:-1].tolist(), abs=0.05)
    # measured in MuJoCo (not the LIPFM): the COM stays near its height, the pelvis upright
    assert np.all(np.abs(short_walk["com_z"] - 0.74) < 0.03)
    # only one foot loaded: the measured centre of pressure lies inside that foot (contact physics)
    left_only = (short_walk["foot_force_left"] > 10.0) & (short_walk["foot_force_right"] == 0.0)
    right_only = (short_walk["foot_force_right"] > 10.0) & (short_walk["foot_force_left"] == 0.0)
    assert left_only.sum() > 300 and right_only.sum() > 300  # both feet carried the robot alone
    foot_x = np.where(left_only, short_walk["left_sole_x"], short_walk["right_sole_x"])
    ok = left_only | right_only
    assert np.all(np.abs(short_walk["measured_zmp_x"][ok] - foot_x[ok]) <= 0.09 + 1e-3)
    # the walk went forward
    assert short_walk["com_x"][-1] > 0.1


def test_a_large_push_without_reaction_is_detected_as_a_fall():
    r = simulate_fullbody(None, {"controller.type": "none", "gait.number_of_steps": 3, "push.force": [400.0, 0.0],
                                 "push.step": 1})
    s = r.core_summary
    assert s["fell"] is True and s["recovered"] is False
    assert s["fall_reason"] and s["fall_time_s"] > 0.7


def test_debris_blocks_are_seeded():
    a = model_xml(FullBodySettings(debris_count=5, debris_seed=1))
    assert a == model_xml(FullBodySettings(debris_count=5, debris_seed=1))
    assert a != model_xml(FullBodySettings(debris_count=5, debris_seed=2))
    assert a.count('name="debris') == 5 and model_xml(FullBodySettings()) is None


def test_cli_rejects_bad_fullbody_input():
    p = run_cli("fullbody", "simulate", "--debris", "-1")
    assert p.returncode == 2 and "fullbody.debris_count" in p.stderr and "Traceback" not in p.stderr
    p = run_cli("fullbody")
    assert p.returncode == 2 and "simulate, max-push or robot" in p.stderr


def test_cli_fullbody_simulate_writes_the_lipfm_summary_fields(write, tmp_path):
    import json

    scenario = write("short.toml", "[gait]\nnumber_of_steps = 2\n[push]\nforce = [0.0, 0.0]\n")
    out = tmp_path / "fb"
    p = run_cli("fullbody", "simulate", scenario, "--controller", "nmpc", "--out", out, "--no-figure")
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    lipfm = run_cli("simulate", scenario, "--controller", "nmpc", "--out", tmp_path / "lipfm", "--no-figure")
    assert lipfm.returncode == 0, lipfm.stderr
    ref = json.loads((tmp_path / "lipfm" / "summary.json").read_text())
    assert set(ref) - set(s) == set()  # every LIPFM summary field is there
    assert s["plant"] == "mujoco full body" and s["recovered"] is True
    log = np.load(out / "log.npz")
    assert {"dcm_x", "com_z", "measured_zmp_x", "pelvis_z"} <= set(log.files)


def test_bad_wholebody_settings_name_the_field():
    from dcmpc.errors import ScenarioError
    from dcmpc.fullbody.wholebody import WholeBodySettings

    with pytest.raises(ScenarioError, match=r"fullbody\.wholebody\.ankle_return_time: must be in \(0, 10\] s"):
        simulate_fullbody(None, SHORT, FullBodySettings(wholebody=WholeBodySettings(ankle_return_time=0.0)))
    with pytest.raises(ScenarioError, match=r"fullbody\.wholebody\.zmp_integral: must be in \[0, 100\] 1/s"):
        WholeBodySettings(zmp_integral=-1.0).validate()


def test_late_touchdown_lowers_a_landed_foot_until_it_carries_load():
    # the walker has landed the right foot (support 0: both stand) but its force sensor reads nothing: its
    # target keeps descending at touchdown_speed (to at most touchdown_depth below the floor); once it
    # carries touchdown_force m g it stays on the walker's target; a swing foot is never touched
    from dcmpc.errors import ScenarioError
    from dcmpc.fullbody.wholebody import WholeBody, WholeBodySettings

    b = Biped()
    s = WholeBodySettings(touchdown_force=0.1, touchdown_speed=0.3, touchdown_depth=0.03)
    wb = WholeBody(b, 3.6, 0.001, s)
    wb.start(np.array([0.0, 0.0, 0.74]), 0.8)
    loaded = np.array([[0.5 * b.mass * 9.81, 0.0, 0.0], [0.0, 0.0, 0.0]])  # left carries, right does not
    left, right = np.zeros(3), np.zeros(3)
    wb.touchdown(1, loaded, left, right)  # left stance, right swings: the right foot lifts off
    assert not wb.landed[1] and right[2] == 0.0
    depths = []
    for _ in range(200):  # the walker lands it (double support), the sensor still reads 0
        left[2] = right[2] = 0.0
        wb.touchdown(0, loaded, left, right)
        depths.append(-right[2])
    assert left[2] == 0.0 and depths[0] == pytest.approx(0.3e-3) and depths[50] == pytest.approx(0.3 * 0.051)
    assert max(depths) == pytest.approx(0.03) and not wb.landed[1]
    loaded[1, 0] = 0.1 * b.mass * 9.81 + 1.0
    left[2] = right[2] = 0.0
    wb.touchdown(0, loaded, left, right)
    assert wb.landed[1] and right[2] == 0.0
    with pytest.raises(ScenarioError, match=r"fullbody\.wholebody\.touchdown_speed: must be in \(0, 2\] m/s"):
        WholeBodySettings(touchdown_speed=0.0).validate()


def test_zmp_stabiliser_moves_the_cmp_against_a_zmp_running_ahead():
    """A measured centre of pressure 1 cm ahead (+x) and 1 cm left (+y) of the command: after
    0.5 s the integral shifts the CMP the desired COM is integrated under backward and right
    (so the COM accelerates toward the lead), by at most zmp_integral_max."""
    from dcmpc.fullbody.wholebody import WholeBody, WholeBodySettings

    b = Biped()
    s = WholeBodySettings(zmp_integral=20.0, zmp_integral_max=0.05)
    wb = WholeBody(b, 3.6, 0.001, s)
    wb.start(np.array([0.0, 0.0, 0.74]), 0.8)
    zmp_cmd = np.array([0.05, 0.10])
    forces = np.array([[400.0, 400.0 * 0.06, 400.0 * 0.11], [0.0, 0.0, 0.0]])
    for _ in range(500):
        wb.stabilise(zmp_cmd, forces)
    np.testing.assert_allclose(wb.zmp_err, [0.01, 0.01], atol=1e-6)
    assert 0.0 < wb.zmp_int[0] <= 0.05 and 0.0 < wb.zmp_int[1] <= 0.05
    ctrl = np.zeros(b.model.nu)
    mujoco.mj_forward(b.model, b.data)
    wb.control(np.array([0.0, 0.0, 0.74]), np.zeros(3), b.data.xpos[b.pelvis], b.data.xmat[b.pelvis], zmp_cmd,
               np.zeros(2), np.array([0.0, 0.11, 0.0]), np.array([0.0, -0.11, 0.0]), ctrl)
    np.testing.assert_allclose(wb.p_eff, zmp_cmd - wb.zmp_int)
    # unloaded feet (flight, fz < 50 N): the stabiliser holds its state
    held = wb.zmp_int.copy()
    wb.stabilise(zmp_cmd, np.zeros((2, 3)))
    np.testing.assert_array_equal(wb.zmp_int, held)


def test_foot_forces_count_contacts_with_debris_blocks():
    """Standing on a 1 cm plate (a world geom like the debris blocks): the measured vertical
    foot forces carry the robot's weight and their centre of pressure lies between the feet."""
    from dcmpc.fullbody.model import DEFAULT_MODEL
    from dcmpc.fullbody.wholebody import WholeBody, WholeBodySettings

    with open(DEFAULT_MODEL, encoding="utf-8") as f:
        xml = f.read()
    plate = '<geom name="plate" type="box" size="0.5 0.5 0.005" pos="0 0 0.005"/>\n    <geom name="floor"'
    b = Biped(xml=xml.replace('<geom name="floor"', plate, 1))
    m, d = b.model, b.data
    wb = WholeBody(b, 3.6, m.opt.timestep, WholeBodySettings())
    wb.pose(np.array([0.0, 0.0, 0.83]), np.array([0.0, 0.11, 0.012]), np.array([0.0, -0.11, 0.012]), np.zeros(2))
    mujoco.mj_forward(m, d)
    d.ctrl[b.leg_ctrl["l"]] = d.qpos[b.leg_qpos["l"]]
    d.ctrl[b.leg_ctrl["r"]] = d.qpos[b.leg_qpos["r"]]
    for _ in range(500):
        mujoco.mj_step(m, d)
    forces = b.foot_forces(np.zeros((2, 3)))
    weight = b.mass * 9.81
    assert forces[:, 0].sum() == pytest.approx(weight, rel=0.1)
    assert forces[0, 0] > 0.3 * weight and forces[1, 0] > 0.3 * weight
    assert abs(forces[:, 2].sum() / forces[:, 0].sum()) < 0.11


def test_fullbody_max_push_checks_and_writes_its_out(tmp_path, monkeypatch, capsys):
    # --out FILE.json as for max-push: refused before the search, else the printed JSON also goes there
    from dcmpc import cli
    from dcmpc.cli import fullbody as fullbody_cli

    assert cli.main(["fullbody", "max-push", "--out", ""]) == 2
    assert "--out: must be a file path, got ''" in capsys.readouterr().err
    found = {"max_force_N": 123.0}
    monkeypatch.setattr(fullbody_cli, "search", lambda args, **kw: dict(found))
    target = tmp_path / "fb.json"
    assert cli.main(["fullbody", "max-push", "--out", str(target), "--quiet"]) == 0
    import json
    written = json.loads(target.read_text())
    assert written["max_force_N"] == 123.0 and written["plant"] == "mujoco full body"


def _turning_steps(step_length=0.15, step_width=0.22, radius=0.55):
    """4 steps turning 15 degrees each (60 degrees), then a straight step and the closing one."""
    import math

    from dcmpc import footsteps

    steps = footsteps.turn_steps(math.radians(60), radius, straight_before=1, straight_after=1,
                                 step_length=step_length, step_width=step_width)
    turns = np.diff([0.0] + [s["yaw"] for s in steps])
    assert np.sum(np.abs(turns - math.radians(15)) < 1e-9) == 4
    return steps


def test_gazelle_like_body_walks_a_turning_plan():
    steps = _turning_steps()
    r = simulate_fullbody({"gait": {"steps": steps}, "controller": {"type": "nmpc"}, "push": {"force": [0.0, 0.0]}})
    s = r.core_summary
    assert s["recovered"] and not s["fell"], s["fall_reason"]
    assert s["touchdowns"] == len(steps)
    # every touchdown: the landed sole's heading within 0.05 rad of the plan's (measured max 0.025 rad,
    # RMS 0.018), its centre within 3 cm of the walker's (adapted) target (measured RMS 1.2 cm)
    assert s["foothold_yaw_error_max_rad"] < 0.05, s
    assert s["foothold_error_rms_m"] < 0.03, s
    final = steps[-1]["yaw"]
    for ch in ("pelvis_yaw", "left_sole_yaw", "right_sole_yaw"):  # the body turned with the feet
        assert abs(r[ch][-1] - final) < 0.05, (ch, r[ch][-1])
    assert np.max(np.abs(r["pelvis_yaw"])) < final + 0.05


def test_fullbody_refuses_continuous_walking_naming_the_key():
    from dcmpc.errors import ScenarioError

    with pytest.raises(ScenarioError) as e:
        simulate_fullbody({"gait": {"walk_velocity": [0.2, 0.0, 0.0]}})
    assert e.value.key == "gait.walk_velocity"


def test_gazelle_like_body_recovers_a_push_inside_the_turn():
    # 150 N along +y (world) for 0.05 s, 0.2 s into step 3 (its support foot heads 0.52 rad);
    # measured: 150 N and 300 N +y, 200 N -y, 200 N and 400 N +x recovered at this point
    r = simulate_fullbody({"gait": {"steps": _turning_steps()}, "controller": {"type": "nmpc"},
                           "push": {"force": [0.0, 150.0], "step": 3, "time": 0.2, "duration": 0.05}})
    s = r.core_summary
    assert s["recovered"] and s["push_complete"], s["fall_reason"]
    assert s["foothold_yaw_error_max_rad"] < 0.05, s
