"""Debris and video for the humanoids (G1): the blocks' layout on the robot's path, the sole boxes that
touch only the blocks, the foot force sensors counting block contacts, the support points of an uneven
sole, and one rendered frame with the push arrow (skipped where no offscreen OpenGL works). Skipped
without mujoco, pin or example-robot-data."""
import os

import numpy as np
import pytest

from dcmpc.errors import ScenarioError
from dcmpc.fullbody.debris import Debris, block_layout, humanoid_area, humanoid_blocks, support_points

mujoco = pytest.importorskip("mujoco", reason="mujoco not installed (pip install '.[fullbody]')")
pytest.importorskip("pinocchio", reason="pin not installed (pip install '.[fullbody]')")
try:
    from dcmpc.fullbody.humanoids import robots_folder

    robots_folder()
except ImportError:
    pytest.skip("example-robot-data not installed (pip install '.[fullbody]')", allow_module_level=True)

from dcmpc.fullbody.humanoid_model import Humanoid  # noqa: E402
from dcmpc.fullbody.humanoid_walk import foot_forces  # noqa: E402


def test_block_layout_is_seeded_and_inside_the_path():
    a = block_layout(40, 1, (0.1, 0.8), (-0.2, 0.2))
    assert a == block_layout(40, 1, (0.1, 0.8), (-0.2, 0.2)) and a != block_layout(40, 2, (0.1, 0.8), (-0.2, 0.2))
    xy = np.array(a)[:, :2]
    assert np.all((xy[:, 0] >= 0.1) & (xy[:, 0] <= 0.8) & (np.abs(xy[:, 1]) <= 0.2))
    footholds = [(0.0, -0.12), (0.05, 0.12), (0.15, -0.12), (0.7, 0.12)]
    xr, yr = humanoid_area([np.array((0.0, 0.12)), np.array((0.0, -0.12))], footholds, (-0.08, 0.09), 0.12)
    assert xr[0] > 0.09 and xr[1] > 0.7 + 0.09 and yr == pytest.approx((-0.22, 0.22))
    with pytest.raises(ScenarioError, match="fullbody.debris_count"):
        Debris(count=-1).validate()
    with pytest.raises(ScenarioError, match="fullbody.debris_seed"):
        Debris(count=1, seed=-3).validate()


def test_the_gazelle_like_layout_is_drawn_as_before():
    # model_xml drew x, y, yaw per block from default_rng(seed): block_layout draws the same sequence
    from dcmpc.fullbody.simulate import FullBodySettings, model_xml

    xml = model_xml(FullBodySettings(debris_count=3, debris_seed=7))
    rng = np.random.default_rng(7)
    for i in range(3):
        x, y, yaw = rng.uniform(0.15, 1.0), rng.uniform(-0.25, 0.25), rng.uniform(0, np.pi)
        assert f'pos="{x:.4f} {y:.4f} 0.0050" euler="0 0 {yaw:.4f}"' in xml


def test_support_points_keep_the_hull_of_the_contacts():
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0], [0.2, 0.9, 0]], float)
    p = support_points(sq)
    assert p.shape == (4, 3) and {tuple(r) for r in p[:, :2]} == {(0, 0), (1, 0), (1, 1), (0, 1)}
    two = support_points(np.array([[0, 0, 0], [0.1, 0, 0]], float))
    assert two.shape == (4, 3) and {tuple(r) for r in two[:, :2]} == {(0, 0), (0.1, 0)}
    octagon = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    p = support_points(octagon)
    assert len({tuple(np.round(r, 9)) for r in p}) == 4  # 4 distinct hull vertices (largest area)


def _settle_on(h, x, steps=300):
    """G1 standing with both soles at x (the ankles' midpoint), its posture held by a joint PD."""
    q = h.standing_configuration(x, 0.0)
    q[2] += 0.012  # above a 1 cm block, dropped onto it
    h.set_mujoco_state(q)
    m, d = h.model, h.data
    for _ in range(steps):
        qj = d.qpos[h.mj_qadr]
        h.apply_torques(300.0 * (h.q_posture - qj) - 10.0 * d.qvel[h.mj_dadr])
        mujoco.mj_step(m, d)


def test_a_block_under_the_middle_of_the_sole_is_felt_and_the_flat_model_is_unchanged():
    flat = Humanoid("g1")
    assert not any("sole_box" in (flat.model.geom(g).name or "") for g in range(flat.model.ngeom))
    # one block under the middle of both soles (between the corner spheres), wider than the feet apart
    ankle_x = 0.0
    blk = [{"name": "debris0", "size": [0.03, 0.2, 0.005], "pos": [ankle_x + 0.035, 0.0, 0.005],
            "quat": [1.0, 0.0, 0.0, 0.0], "rgba": [0.5, 0.3, 0.2, 1.0]}]
    h = Humanoid("g1", debris_xml=blk)
    m, d = h.model, h.data
    boxes = [m.geom(f"{f}_sole_box").id for f in h.spec.feet]
    _settle_on(h, ankle_x)
    mujoco.mj_forward(m, d)
    touching = set()
    floor = h.floor
    for i in range(d.ncon):
        c = d.contact[i]
        touching |= {(c.geom1, c.geom2), (c.geom2, c.geom1)}
    blk_id = m.geom("debris0").id
    assert any((b, blk_id) in touching for b in boxes)  # the sole boxes rest on the block
    assert not any((b, floor) in touching for b in boxes)  # and never touch the floor
    forces = foot_forces(h, np.zeros((2, 3)))
    weight = h.mass * 9.81
    assert forces[:, 0].sum() == pytest.approx(weight, rel=0.15)  # the block contacts are counted
    # the QP's contact points of a sole on the block: inside the sole, spanning the block's width
    from dcmpc.fullbody.debris import UnevenSupport

    flat_pts = [p.copy() for p in h.sole_points]
    u = UnevenSupport(h)
    u.update((True, True))
    assert u.on_block == [True, True]
    for side in (0, 1):
        p = h.sole_points[side]
        assert p.shape == (4, 3) and np.all(np.isfinite(p))
        assert p[:, 0].min() >= flat_pts[side][:, 0].min() - 0.01 and p[:, 0].max() <= flat_pts[side][:, 0].max() + 0.01
    u.update((False, False))  # not in stance: the flat points again
    for side in (0, 1):
        np.testing.assert_array_equal(h.sole_points[side], flat_pts[side])


def _can_render():
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
        r.close()
    except Exception:  # noqa: BLE001 - no offscreen OpenGL here
        return False
    return True


def test_a_g1_video_frame_shows_the_push_arrow(tmp_path):
    if not _can_render():
        pytest.skip("no offscreen OpenGL (MUJOCO_GL=egl/osmesa)")
    from dcmpc.fullbody.video import VideoRecorder

    h = Humanoid("g1", debris_xml=humanoid_blocks(Debris(5, 1), (0.15, 0.5), (-0.2, 0.2)))
    q = h.standing_configuration()
    h.set_mujoco_state(q)
    mujoco.mj_forward(h.model, h.data)
    v = VideoRecorder(str(tmp_path / "v.mp4"), h, width=320, height=180)
    v(h, 0.0, np.zeros(2))
    v(h, 0.033, np.array((200.0, 0.0)))
    assert v.first_push_frame == 1
    arrows = [v.renderer.scene.geoms[i].type for i in range(v.renderer.scene.ngeom)]
    assert mujoco.mjtGeom.mjGEOM_ARROW in arrows
    a, b = v.frames
    assert a.shape == (180, 320, 3) and a.std() > 5  # the robot and the floor, not a blank frame
    red = (b[..., 0] > 150) & (b[..., 1] < 80) & (b[..., 2] < 80)
    red0 = (a[..., 0] > 150) & (a[..., 1] < 80) & (a[..., 2] < 80)
    assert red.sum() > red0.sum() + 50  # the red torso and arrow while the push acts
    assert v.save_frame(str(tmp_path / "push.png")) and (tmp_path / "push.png").stat().st_size > 1000
    path = v.close()
    assert os.path.getsize(path) > 1000


def test_cli_video_checks_its_flags_before_writing(tmp_path):
    from conftest import run_cli

    out = tmp_path / "v"
    p = run_cli("fullbody", "video", "--steps", "0", "--out", out)
    assert p.returncode == 2 and "gait.number_of_steps" in p.stderr and "--steps" in p.stderr
    assert not out.exists()
    p = run_cli("fullbody", "simulate", "--robot", "g1", "--debris", "-2", "--out", out)
    assert p.returncode == 2 and "fullbody.debris_count" in p.stderr and not out.exists()
