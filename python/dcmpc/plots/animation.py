"""Animation of one walk: a top view and a stick-figure side view, written as GIF or MP4.

Left, top view (x forward, y left): both feet as they move (filled while on the ground, outlined
in swing; left foot yellow, right grey), the COM trail, the DCM and the CMP, and the push as a red
arrow at the COM while it acts. Right, side view (x–z): the COM at the constant height z_c, legs
from the COM to both feet (heights from the swing-foot log), the torso (0.45 m line through the
COM tilted by the logged pitch angle, drawn with positive = top toward +x), the DCM and the CMP on the
ground. The views span the whole walk (fixed limits, so that only the moving artists are redrawn
per frame: blitting, ~20x faster than a full draw); a walk longer than 2.6 m in x instead gets views
that follow the COM (full redraw per frame).

Frames are sampled at ``fps`` frames per second of animation time; ``speed`` is simulated seconds
per animation second (1 = real time). At the defaults (25 fps, 640 × 288 px) a 7.5 s walk gives
189 frames: GIF ≈ 0.8 MB, MP4 ≈ 0.1 MB (measured for the Fig. 3 forward push). GIF via imageio
(Pillow); MP4 via imageio's FFMPEG plugin with the ffmpeg binary bundled by ``imageio-ffmpeg``
(a clear RuntimeError when it is missing).
"""
from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Dict, Optional, Tuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from . import style

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result

TORSO_LENGTH = 0.45   # m, drawing only
FIGSIZE = (8.0, 3.6)  # in
DPI = 80              # -> 640 x 288 px (multiples of 16, as H.264 wants)
MAX_FIXED_SPAN = 2.6  # m: a longer walk gets views that follow the COM
GROUND_Z = 1e-4       # m: a foot lower than this is drawn as on the ground


def ffmpeg_available() -> bool:
    """True when imageio-ffmpeg and its bundled ffmpeg binary are there (MP4 output possible)."""
    try:
        import imageio_ffmpeg

        return os.path.exists(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:  # noqa: BLE001 - any failure means: no MP4
        return False


def frame_indices(result: "Result", fps: float, speed: float = 1.0,
                  time_window: Optional[Tuple[float, float]] = None) -> np.ndarray:
    """Log rows shown as frames: one every ``speed / fps`` simulated seconds inside ``time_window``."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 60):
        raise ValueError(f"fps: must be in [1, 60] frames/s, got {fps!r}")
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0.05 <= speed <= 20):
        raise ValueError(f"speed: must be in [0.05, 20] simulated s per s, got {speed!r}")
    t = result.t
    if not len(t):
        raise ValueError("result: the log is empty, nothing to animate")
    lo, hi = time_window if time_window is not None else (float(t[0]), float(t[-1]))
    if not hi > lo:
        raise ValueError(f"time_window: end must be > start, got {time_window!r}")
    times = np.arange(lo, hi + 1e-9, speed / fps)
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
    return np.unique(idx)


class _Scene:
    """The two views with artists updated per frame."""

    def __init__(self, result: "Result"):
        self.r = result
        sc = result.scenario
        self.length, self.width = sc.robot["foot_length"], sc.robot["foot_width"]
        self.zc = sc.robot["com_height"]
        self.fig = Figure(figsize=FIGSIZE, dpi=DPI)  # fixed layout: the blitted background must not move
        FigureCanvasAgg(self.fig)
        self.top = self.fig.add_axes((0.07, 0.27, 0.42, 0.60))
        self.side = self.fig.add_axes((0.57, 0.15, 0.41, 0.74))
        f = np.hypot(result["push_force_x"], result["push_force_y"])
        self.fmax = float(f.max()) if f.max() > 0 else 1.0
        xs = np.concatenate([result["com_x"], result["left_foot_x"], result["right_foot_x"], result["dcm_x"]])
        self.x_range = (float(np.min(xs)) - 0.25, float(np.max(xs)) + 0.25)
        self.follow = self.x_range[1] - self.x_range[0] > MAX_FIXED_SPAN

        top = self.top
        self.feet = {}
        for side, colour in (("left", style.LEFT_FOOT), ("right", style.RIGHT_FOOT)):
            rect = Rectangle((0, 0), self.length, self.width, ec=colour, lw=1.5, zorder=3)
            top.add_patch(rect)
            self.feet[side] = (rect, colour)
        (self.trail,) = top.plot([], [], color=style.COM, lw=1.2, zorder=4)
        (self.com,) = top.plot([], [], "o", color=style.COM, ms=6, zorder=6, label="COM")
        (self.dcm,) = top.plot([], [], "o", color=style.DCM, ms=5, zorder=6, label="DCM")
        (self.cmp,) = top.plot([], [], "x", color=style.SIGNAL, ms=7, mew=2, zorder=6, label="CMP")
        (self.push_top,) = top.plot([], [], color=style.PUSH, lw=3, zorder=7, solid_capstyle="butt")
        (self.push_tip,) = top.plot([], [], marker=">", color=style.PUSH, ms=8, zorder=7, ls="none")
        top.set_aspect("equal", adjustable="box")
        top.set_ylim(-0.42, 0.42)
        top.set_xlabel("x [m]", fontsize=8)
        top.set_ylabel("y [m]", fontsize=8)
        top.set_title("top view", fontsize=9, loc="left")
        top.grid(True, color="0.92", lw=0.5)
        top.tick_params(labelsize=7)
        top.legend(handles=[Line2D([], [], marker="o", ls="none", color=style.COM, label="COM"),
                            Line2D([], [], marker="o", ls="none", color=style.DCM, label="DCM"),
                            Line2D([], [], marker="x", ls="none", mew=2, color=style.SIGNAL, label="CMP")],
                   loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7, ncol=3, frameon=False,
                   handletextpad=0.2, columnspacing=0.8)

        side = self.side
        side.axhline(0.0, color="0.3", lw=1.2)
        self.legs = {}
        for s, colour in (("left", style.LEFT_FOOT), ("right", style.RIGHT_FOOT)):
            (leg,) = side.plot([], [], color=colour, lw=3.0, solid_capstyle="round", zorder=3)
            (foot,) = side.plot([], [], color=colour, lw=5.0, solid_capstyle="butt", zorder=4)
            self.legs[s] = (leg, foot)
        (self.torso,) = side.plot([], [], color=style.SIGNAL, lw=4.0, solid_capstyle="round", zorder=5)
        (self.com_side,) = side.plot([], [], "o", color=style.COM, ms=9, zorder=6)
        (self.dcm_side,) = side.plot([], [], "^", color=style.DCM, ms=7, zorder=6, clip_on=False)
        (self.cmp_side,) = side.plot([], [], "x", color=style.SIGNAL, ms=7, mew=2, zorder=6, clip_on=False)
        (self.push_side,) = side.plot([], [], color=style.PUSH, lw=3, zorder=7)
        (self.push_side_tip,) = side.plot([], [], marker=">", color=style.PUSH, ms=8, zorder=7, ls="none")
        side.set_aspect("equal", adjustable="box")
        side.set_ylim(-0.08, self.zc + TORSO_LENGTH + 0.12)
        side.set_xlabel("x [m]", fontsize=8)
        side.set_ylabel("z [m]", fontsize=8)
        side.set_title("side view (stick figure)", fontsize=9, loc="left")
        side.grid(True, color="0.92", lw=0.5)
        side.tick_params(labelsize=7)
        self.clock = top.text(0.99, 0.02, "", transform=top.transAxes, ha="right", va="bottom", fontsize=8)
        self.fig.suptitle(f"{result.controller} · {result.outcome()}", fontsize=9)
        self.label = ""
        self.animated = [r for r, _c in self.feet.values()] + [
            self.trail, self.com, self.dcm, self.cmp, self.push_top, self.push_tip, self.clock] + [
            a for pair in self.legs.values() for a in pair] + [
            self.torso, self.com_side, self.dcm_side, self.cmp_side, self.push_side, self.push_side_tip]
        self.background = None
        if not self.follow:
            top.set_xlim(*self.x_range)
            side.set_xlim(*self.x_range)
            for a in self.animated:
                a.set_animated(True)
            self.fig.canvas.draw()
            self.background = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, k: int) -> np.ndarray:
        r = self.r
        cx, cy = r["com_x"][k], r["com_y"][k]
        for s, (rect, colour) in self.feet.items():
            fx, fy, fz = r[f"{s}_foot_x"][k], r[f"{s}_foot_y"][k], r[f"{s}_foot_z"][k]
            rect.set_xy((fx - self.length / 2, fy - self.width / 2))
            rect.set_facecolor((*colour, 0.6) if fz < GROUND_Z else "none")
            leg, foot = self.legs[s]
            leg.set_data([cx, fx], [self.zc, fz])
            foot.set_data([fx - self.length / 2, fx + self.length / 2], [fz, fz])
        start = max(0, k - 2500)
        self.trail.set_data(r["com_x"][start:k + 1], r["com_y"][start:k + 1])
        self.com.set_data([cx], [cy])
        self.dcm.set_data([r["dcm_x"][k]], [r["dcm_y"][k]])
        self.cmp.set_data([r["cmp_x"][k]], [r["cmp_y"][k]])
        fx, fy = r["push_force_x"][k], r["push_force_y"][k]
        if fx or fy:
            scale = 0.25 / self.fmax  # the largest push is a 0.25 m arrow
            tail = (cx - scale * fx, cy - scale * fy)
            self.push_top.set_data([tail[0], cx], [tail[1], cy])
            self.push_tip.set_data([cx], [cy])
            self.push_tip.set_marker((3, 0, math.degrees(math.atan2(fy, fx)) - 90))
            self.push_side.set_data([cx - scale * fx, cx], [self.zc, self.zc])
            self.push_side_tip.set_data([cx], [self.zc] if fx else [])
            self.push_side_tip.set_marker(">" if fx >= 0 else "<")
        else:
            for a in (self.push_top, self.push_tip, self.push_side, self.push_side_tip):
                a.set_data([], [])
        pitch = r["torso_pitch"][k]
        sx, sz = TORSO_LENGTH * math.sin(pitch), TORSO_LENGTH * math.cos(pitch)
        self.torso.set_data([cx - 0.3 * sx, cx + 0.7 * sx], [self.zc - 0.3 * sz, self.zc + 0.7 * sz])
        self.com_side.set_data([cx], [self.zc])
        self.dcm_side.set_data([r["dcm_x"][k]], [0.0])
        self.cmp_side.set_data([r["cmp_x"][k]], [0.0])
        self.clock.set_text(f"t = {r.t[k]:5.2f} s" + ("   PUSH" if (fx or fy) else ""))
        canvas = self.fig.canvas
        if self.follow:
            self.top.set_xlim(cx - 0.55, cx + 0.55)
            self.side.set_xlim(cx - 0.6, cx + 0.6)
            canvas.draw()
        else:
            canvas.restore_region(self.background)
            for a in self.animated:
                a.axes.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def render_frames(result: "Result", fps: float = 25, *, speed: float = 1.0,
                  time_window: Optional[Tuple[float, float]] = None):
    """Yield the frames (H x W x 3 uint8 arrays)."""
    scene = _Scene(result)
    for k in frame_indices(result, fps, speed, time_window):
        yield scene.draw(int(k))


def _check_path(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"path: must end in .gif or .mp4, got {path!r}")
    if ext == ".mp4" and not ffmpeg_available():
        raise RuntimeError("MP4 needs the ffmpeg binary of the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                           "write a .gif instead")
    return ext


def _write(result: "Result", paths, fps: float, speed: float, time_window) -> None:
    """Render the frames once and append each to every output (GIF / MP4), then rename into place."""
    import imageio.v2 as imageio

    exts = [_check_path(p) for p in paths]
    frame_indices(result, fps, speed, time_window)  # validates fps, speed and the window before any file is opened
    frames = render_frames(result, fps, speed=speed, time_window=time_window)
    tmps = [p + ".part" + e for p, e in zip(paths, exts)]
    writers = []
    try:
        for tmp, ext in zip(tmps, exts):
            os.makedirs(os.path.dirname(os.path.abspath(tmp)) or ".", exist_ok=True)
            if ext == ".gif":
                writers.append(imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0))
            else:
                writers.append(imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                                  quality=6, macro_block_size=16, ffmpeg_log_level="error"))
        for frame in frames:
            for w in writers:
                w.append_data(frame)
        for w in writers:
            w.close()
        for tmp, path in zip(tmps, paths):
            os.replace(tmp, path)
    finally:
        for w in writers:
            try:
                w.close()
            except Exception:  # noqa: BLE001 - already closed or failed; the temporary file is removed below
                pass
        for tmp in tmps:
            if os.path.exists(tmp):
                os.remove(tmp)


def write_animation(result: "Result", path: str, fps: float = 25, *, speed: float = 1.0,
                    time_window: Optional[Tuple[float, float]] = None) -> str:
    """Write the animation to ``path`` (``.gif`` or ``.mp4``; it appears complete or not at all).

    Args:
        fps: frames per second of the animation [1, 60].
        speed: simulated seconds per animation second [0.05, 20] (1 = real time).
        time_window: (start, end) [s] of simulated time; None: the whole walk.
    Returns the path.
    """
    _write(result, [path], fps, speed, time_window)
    return path


def write_animations(result: "Result", stem: str, fps: float = 25, *, speed: float = 1.0,
                     time_window: Optional[Tuple[float, float]] = None) -> Dict[str, str]:
    """``stem.gif`` always and ``stem.mp4`` when ffmpeg is available, from one rendering;
    returns format -> path."""
    paths = {"gif": stem + ".gif"}
    if ffmpeg_available():
        paths["mp4"] = stem + ".mp4"
    _write(result, list(paths.values()), fps, speed, time_window)
    return paths
