"""Offscreen video of a full-body walk (MuJoCo renderer; EGL on headless Linux).

``VideoRecorder(path, biped)`` is a frame callback for :func:`simulate_fullbody`: every call
renders one frame from a camera following the pelvis (the torso turns red while a push acts)
and ``close()`` writes an MP4 (imageio-ffmpeg) or, if ``path`` ends in .gif or ffmpeg is not
installed, a GIF. Frames are kept in memory until then (960 x 540 RGB, ~1.5 MB each).

| setting  | unit | default | meaning                          |
|----------|------|---------|----------------------------------|
| width    | px   | 960     | frame width (<= model offwidth)   |
| height   | px   | 540     | frame height                      |
| fps      | 1/s  | 30      | playback rate (real time at the default frame_every of 33 ticks) |
"""
from __future__ import annotations

import os
from typing import List

import mujoco
import numpy as np

from ..atomic import atomic_open


class VideoRecorder:
    def __init__(self, path: str, biped, width: int = 960, height: int = 540, fps: float = 30.0):
        self.path = path
        self.b = biped
        self.fps = fps
        self.renderer = mujoco.Renderer(biped.model, height=height, width=width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 2.6
        self.camera.azimuth = 140.0
        self.camera.elevation = -12.0
        self.frames: List[np.ndarray] = []
        self._torso_geom = biped.model.geom("torso").id
        self._torso_rgba = biped.model.geom_rgba[self._torso_geom].copy()

    def __call__(self, biped, t: float, push: np.ndarray) -> None:
        m, d = biped.model, biped.data
        pushed = bool(push[0] != 0.0 or push[1] != 0.0)
        m.geom_rgba[self._torso_geom] = (0.85, 0.15, 0.1, 1.0) if pushed else self._torso_rgba
        p = d.xpos[biped.pelvis]
        self.camera.lookat[:] = (p[0], p[1], 0.6)
        self.renderer.update_scene(d, self.camera)
        self.frames.append(self.renderer.render().copy())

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
