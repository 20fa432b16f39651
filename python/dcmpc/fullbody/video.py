"""Offscreen video of a full-body walk (MuJoCo renderer; EGL on headless Linux).

``VideoRecorder(path, body)`` is a frame callback for :func:`simulate_fullbody` (``body``: the
Gazelle-like ``Biped``) and for :func:`dcmpc.fullbody.humanoid_walk.walk_humanoid` (a ``Humanoid``:
G1, Talos): every call renders one frame from a camera following the pelvis / root link (the torso
turns red while a push acts) with the **push as a red arrow** at the pushed body, pointing along the
force (length 3 mm per N, at most 0.8 m), and ``close()`` writes an MP4 (imageio-ffmpeg) or, if
``path`` ends in .gif or ffmpeg is not installed, a GIF. The push lasts only a frame or two
(0.05 s at 30 fps), so after it ends the arrow stays, translucent, for ``PUSH_AFTERGLOW`` s.
``first_push_frame`` is the first frame rendered while the push acts (``save_frame`` writes a PNG).
Frames are kept in memory until then (960 x 540 RGB, ~1.5 MB each).

The humanoids are simulated without their visual meshes; the video draws them from a second,
render-only model of the same URDF with the meshes kept (:func:`dcmpc.fullbody.humanoid_model.render_model`),
into which each frame's simulated joint positions are copied: rendering does not touch the simulation.

| setting  | unit | default | meaning                          |
|----------|------|---------|----------------------------------|
| width    | px   | 960     | frame width (<= model offwidth)   |
| height   | px   | 540     | frame height                      |
| fps      | 1/s  | 30      | playback rate (real time at the default frame_every of 33 ticks) |
"""
from __future__ import annotations

import os
from typing import List, Optional

import mujoco
import numpy as np

from ..atomic import atomic_open


PUSH_AFTERGLOW = 0.3  # [s] the translucent arrow after a push
ARROW_M_PER_N = 0.003  # [m/N]


class VideoRecorder:
    def __init__(self, path: str, biped, width: int = 960, height: int = 540, fps: float = 30.0):
        self.path = path
        self.fps = fps
        self.humanoid = hasattr(biped, "spec")  # a Humanoid (G1, Talos), else the Gazelle-like Biped
        if self.humanoid:
            from .humanoid_model import render_model

            self.model = render_model(biped.spec.name, getattr(biped, "debris_xml", None))
            self.data = mujoco.MjData(self.model)
            if self.model.nq != biped.model.nq:
                raise RuntimeError("render model and simulated model differ in their joints")
            self.follow = self.model.body(biped.spec.root).id
            torso = self.model.body(biped.spec.torso).id
            self._sim_follow = biped.model.body(biped.spec.root).id
            self.lookat_z = None
        else:
            self.model, self.data = biped.model, biped.data
            self.follow = self._sim_follow = biped.pelvis
            torso = self.model.geom("torso").id
            self.lookat_z = 0.6
        m = self.model
        self.renderer = mujoco.Renderer(m, height=height, width=width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 2.6 if not self.humanoid else 2.4
        self.camera.azimuth = 140.0 if not self.humanoid else 115.0
        self.camera.elevation = -12.0 if not self.humanoid else -10.0
        self.frames: List[np.ndarray] = []
        if self.humanoid:  # every visual geom of the torso body
            self._torso_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == torso and m.geom_group[g] == 0]
        else:
            self._torso_geoms = [torso]
        self._torso_rgba = m.geom_rgba[self._torso_geoms].copy()
        self._last_push = None  # (force, time) of the last push seen
        self.first_push_frame: Optional[int] = None

    def __call__(self, biped, t: float, push: np.ndarray) -> None:
        m, d = self.model, self.data
        if self.humanoid:  # the simulated pose into the render model
            d.qpos[:] = biped.data.qpos
            mujoco.mj_kinematics(m, d)
        pushed = bool(push[0] != 0.0 or push[1] != 0.0)
        m.geom_rgba[self._torso_geoms] = (0.85, 0.15, 0.1, 1.0) if pushed else self._torso_rgba
        if pushed:
            self._last_push = (np.array(push[:2], dtype=float), t)
            if self.first_push_frame is None:
                self.first_push_frame = len(self.frames)
        p = d.xpos[self.follow]
        self.camera.lookat[:] = (p[0], p[1], self.lookat_z if self.lookat_z is not None else 0.7 * p[2])
        self.renderer.update_scene(d, self.camera)
        if self._last_push is not None:
            force, t_push = self._last_push
            alpha = 1.0 if pushed else (0.35 if t - t_push <= PUSH_AFTERGLOW else 0.0)
            if alpha > 0.0:
                self._arrow(d.xipos[self.follow], force, alpha)
        self.frames.append(self.renderer.render().copy())

    def _arrow(self, at: np.ndarray, force: np.ndarray, alpha: float) -> None:
        """A red arrow ending at ``at``, along the horizontal ``force``, into the renderer's scene."""
        scene = self.renderer.scene
        n = float(np.hypot(force[0], force[1]))
        if n == 0.0 or scene.ngeom >= scene.maxgeom:
            return
        length = min(0.8, ARROW_M_PER_N * n)
        u = np.array((force[0] / n, force[1] / n, 0.0))
        to = np.asarray(at, dtype=float) - 0.05 * u
        frm = to - length * u
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                            np.array((0.9, 0.1, 0.1, alpha), dtype=np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.03, frm, to)
        scene.ngeom += 1

    def save_frame(self, path: str, index: Optional[int] = None) -> Optional[str]:
        """Write frame ``index`` (default: the first one with the push acting) as a PNG; None when
        there is no such frame."""
        import imageio.v3 as iio

        index = self.first_push_frame if index is None else index
        if index is None or not 0 <= index < len(self.frames):
            return None
        with atomic_open(path) as f:
            iio.imwrite(f, self.frames[index], extension=".png")
        return path

    def close(self) -> str:
        """Write the file (atomically); returns its path."""
        import imageio.v3 as iio

        self.renderer.close()
        path, ext = self.path, os.path.splitext(self.path)[1].lower()
        frames = np.stack(self.frames) if self.frames else np.zeros((1, 8, 8, 3), np.uint8)
        if ext != ".gif":
            try:
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                path, ext = os.path.splitext(path)[0] + ".gif", ".gif"
        with atomic_open(path) as f:
            if ext == ".gif":
                iio.imwrite(f, frames[:, ::2, ::2], extension=".gif", duration=1000.0 / self.fps, loop=0)
            else:
                _write_ffmpeg(f, frames, self.fps)
        return path


def _write_ffmpeg(f, frames: np.ndarray, fps: float) -> None:
    """MP4 (H.264) through imageio-ffmpeg's bundled binary, into the open file f."""
    import tempfile

    import imageio_ffmpeg

    h, w = frames.shape[1:3]
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "v.mp4")
        writer = imageio_ffmpeg.write_frames(out, (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                             macro_block_size=2, quality=7)
        writer.send(None)
        for fr in frames:
            writer.send(np.ascontiguousarray(fr))
        writer.close()
        with open(out, "rb") as src:
            f.write(src.read())
