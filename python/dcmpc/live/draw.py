"""What the live mode draws beside the robot (MuJoCo user-scene geoms) and the offscreen frame with the
overlay text (headless screenshots).

Markers: the DCM (red sphere on the floor), the CMP (green), the planned footholds from the current phase
on (orange discs; the next one, as adapted, larger), the push (magenta arrow ending at the COM, 2 mm per N,
at least 0.25 m) and,
for the LIPFM, the pendulum (a line from the CMP to the COM).
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

PUSH_SCALE = 0.002  # [m/N]
EYE = np.eye(3).ravel()


def _add(scene, kind, size, pos, rgba) -> Optional[object]:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float), EYE, np.asarray(rgba, np.float32))
    scene.ngeom += 1
    return g


def _connector(scene, kind, width, a, b, rgba) -> None:
    import mujoco

    g = _add(scene, kind, (0, 0, 0), (0, 0, 0), rgba)
    if g is not None:
        mujoco.mjv_connector(g, kind, width, np.asarray(a, float), np.asarray(b, float))


def add_markers(scene, session) -> None:
    """Append the markers of the session's current state to an MjvScene (viewer.user_scn or an offscreen scene)."""
    import mujoco

    G = mujoco.mjtGeom
    dcm, _, _ = session.plant.measure()
    tg = session.targets
    _add(scene, G.mjGEOM_SPHERE, (0.03, 0, 0), (dcm[0], dcm[1], 0.03), (0.9, 0.1, 0.15, 1))
    _add(scene, G.mjGEOM_SPHERE, (0.025, 0, 0), (tg.cmp[0], tg.cmp[1], 0.025), (0.1, 0.8, 0.2, 1))
    w = session.walker
    if w is not None:
        fh = w.footholds()
        for j in range(max(w.phase + 1, 0), min(len(fh), w.phase + 6)):
            big = j == w.phase + 1
            _add(scene, G.mjGEOM_CYLINDER, (0.05 if big else 0.035, 0.004, 0), (fh[j][0], fh[j][1], 0.004),
                 (1.0, 0.55, 0.0, 0.95 if big else 0.6))
    com = session.plant.com()
    if session.robot == "lipfm":
        _connector(scene, G.mjGEOM_LINE, 4, (tg.cmp[0], tg.cmp[1], 0.0), com, (0.1, 0.1, 0.1, 1))
    push = session.push_force(session.time)
    if np.any(push != 0):  # the arrow ends at the COM, from where the push comes (at least 0.25 m long)
        f = float(np.hypot(*push))
        length = max(0.25, f * PUSH_SCALE)
        tail = com - np.r_[push / f * length, 0.0]
        _connector(scene, G.mjGEOM_ARROW, 0.03, tail, com, (0.9, 0.0, 0.9, 1))


def follow_camera(cam, session, distance: Optional[float] = None) -> None:
    import mujoco

    com = session.plant.com()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (com[0], com[1], 0.5 * com[2])
    cam.distance = distance if distance is not None else (2.6 if session.robot == "lipfm" else 3.2)
    cam.azimuth = 135.0
    cam.elevation = -20.0


class OffscreenFrame:
    """Renders the session's model (with the markers and, optionally, the overlay text) to an RGB array.
    Needs an OpenGL context: EGL or OSMesa (MUJOCO_GL) or GLX under a (virtual) X display."""

    def __init__(self, model, width: int = 960, height: int = 540) -> None:
        import mujoco

        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self.model = model
        self.width, self.height = width, height
        self.gl = mujoco.GLContext(width, height)
        self.gl.make_current()
        self.ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.ctx)
        self.scene = mujoco.MjvScene(model, maxgeom=20000)
        self.opt = mujoco.MjvOption()
        self.cam = mujoco.MjvCamera()
        self.pert = mujoco.MjvPerturb()
        self.rect = mujoco.MjrRect(0, 0, width, height)

    def render(self, session, overlay: bool = True, hide_robot: bool = False,
               banner: Optional[Tuple[str, str]] = None) -> np.ndarray:
        import mujoco

        m, d = self.model, session.plant.data
        session.plant.sync_model()
        follow_camera(self.cam, session)
        saved = None
        if hide_robot:  # the robot's geoms into group 5, which this option does not draw
            ids = session.plant.robot_geoms
            saved = m.geom_group[ids].copy()
            m.geom_group[ids] = 5
            self.opt.geomgroup[5] = 0
        try:
            self.gl.make_current()
            mujoco.mjv_updateScene(m, d, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
            add_markers(self.scene, session)
            mujoco.mjr_render(self.rect, self.scene, self.ctx)
            if overlay:
                left, right = session.overlay()
                mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, self.rect,
                                   left, right, self.ctx)
                if banner:
                    mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_BIG, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, self.rect,
                                       banner[0], banner[1], self.ctx)
            rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(rgb, None, self.rect, self.ctx)
        finally:
            if saved is not None:
                m.geom_group[ids] = saved
        return np.flipud(rgb).copy()

    def close(self) -> None:
        self.ctx.free()
        self.gl.free()


def save_png(path: str, rgb: np.ndarray) -> str:
    import imageio.v3 as iio

    iio.imwrite(path, rgb)
    return path
