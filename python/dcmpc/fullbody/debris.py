"""Debris: seeded random blocks on the floor along the walk, for both full-body walks.

:func:`block_layout` draws the blocks (x, y, yaw per block from ``numpy.random.default_rng(seed)``,
in that order: the Gazelle-like walk's layout of :func:`dcmpc.fullbody.simulate.model_xml` is drawn
by it). For the humanoids (G1, Talos; :func:`humanoid_blocks`) the blocks go into the MuJoCo world
through ``Humanoid(debris_xml=...)`` and lie on the robot's path: from just ahead of the initial
soles' toes to a sole length past the last nominal foothold, across both feet's tracks
(:func:`humanoid_area`).

| setting | unit | default | range | meaning |
|---|---|---|---|---|
| count   | -    | 0       | [0, 200] integer | number of blocks (0: flat floor) |
| seed    | -    | 0       | integer  | seed of the layout |
| height  | m    | 0.01    | [0, 0.05] | block height |
| size    | m    | 0.04    | [0.005, 0.2] | block side length (square in plan view) |

Contact: the humanoid's sole spheres (its contact points on the floor) collide with the blocks, and
while there are blocks each sole also gets a thin box (the hull of its contact points, 1 cm thick,
bottom at the sole surface) that collides **only with the blocks**: a block under the middle of the
sole is then felt by the sole instead of passing between the four corner spheres. The floor contact,
the QP's contact points and the flat walks are unchanged. The foot force sensors count every
contact of a foot with a world geom (floor and blocks).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import numpy as np

from ..errors import ScenarioError

#: collision bits: floor (contype 1, conaffinity 2) and robot geoms (2, 1) as in humanoid_model.py;
#: the blocks add bit 8 / 4 so that the sole boxes (4 / 8) touch the blocks and nothing else
BLOCK_CONTYPE, BLOCK_CONAFFINITY = 1 | 8, 2 | 4
SOLE_BOX_CONTYPE, SOLE_BOX_CONAFFINITY = 4, 8
SOLE_BOX_THICKNESS = 0.01  # [m]
BLOCK_RGBA = (0.55, 0.35, 0.2, 1.0)


@dataclass
class Debris:
    count: int = 0
    seed: int = 0
    height: float = 0.01
    size: float = 0.04

    def validate(self, prefix: str = "fullbody.debris") -> None:
        checks = [(f"{prefix}_count", isinstance(self.count, int) and not isinstance(self.count, bool)
                   and 0 <= self.count <= 200, "an integer in [0, 200]"),
                  (f"{prefix}_seed", isinstance(self.seed, int) and not isinstance(self.seed, bool)
                   and self.seed >= 0, "an integer >= 0"),
                  (f"{prefix}_height", 0.0 <= self.height <= 0.05, "[0, 0.05] m"),
                  (f"{prefix}_size", 0.005 <= self.size <= 0.2, "[0.005, 0.2] m")]
        for key, ok, rng in checks:
            if not ok:
                raise ScenarioError(key, f"must be {rng}")


def block_layout(count: int, seed: int, x_range: Sequence[float], y_range: Sequence[float]
                 ) -> List[Tuple[float, float, float]]:
    """(x, y, yaw) [m, m, rad] of ``count`` blocks, uniform in the rectangle, yaw uniform in [0, pi)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        x, y = rng.uniform(*x_range), rng.uniform(*y_range)
        out.append((float(x), float(y), float(rng.uniform(0, np.pi))))
    return out


def humanoid_area(initial_feet: Sequence[np.ndarray], footholds: Sequence[Sequence[float]], sole_x: Tuple[float, float],
                  half_width: float, margin_y: float = 0.1) -> Tuple[Tuple[float, float], Tuple[float, float]]:
    """The (x, y) ranges of the blocks on a humanoid's path: x from the initial soles' toes
    (``sole_x`` = sole rear/front about the foothold) plus a block half diagonal to the last
    foothold's toe plus a sole length; y across the feet's tracks (``half_width`` + ``margin_y``)."""
    x0 = max(float(f[0]) for f in initial_feet) + sole_x[1] + 0.03
    x1 = max(float(f[0]) for f in footholds) + sole_x[1] + (sole_x[1] - sole_x[0])
    ys = [float(f[1]) for f in footholds] + [float(f[1]) for f in initial_feet]
    return (x0, max(x1, x0 + 0.05)), (min(ys) - margin_y, max(ys) + margin_y)


def humanoid_blocks(debris: Debris, x_range, y_range) -> List[Dict[str, object]]:
    """The blocks as keyword dicts for ``mujoco.MjSpec.worldbody.add_geom`` (box, on the floor)."""
    half, hz = 0.5 * debris.size, 0.5 * debris.height
    out = []
    for i, (x, y, yaw) in enumerate(block_layout(debris.count, debris.seed, x_range, y_range)):
        out.append({"name": f"debris{i}", "size": [half, half, hz], "pos": [x, y, hz],
                    "quat": [float(np.cos(0.5 * yaw)), 0.0, 0.0, float(np.sin(0.5 * yaw))],
                    "rgba": list(BLOCK_RGBA)})
    return out


def _hull(p: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of planar points p (n, 2), counter-clockwise (monotone chain)."""
    order = sorted(range(len(p)), key=lambda i: (p[i, 0], p[i, 1]))

    def cross(o, a, b):
        return (p[a, 0] - p[o, 0]) * (p[b, 1] - p[o, 1]) - (p[a, 1] - p[o, 1]) * (p[b, 0] - p[o, 0])

    lower: List[int] = []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 1e-12:
            lower.pop()
        lower.append(i)
    upper: List[int] = []
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 1e-12:
            upper.pop()
        upper.append(i)
    return np.array(lower[:-1] + upper[:-1] if len(order) > 1 else order, dtype=int)


def _area(p: np.ndarray) -> float:
    """Area of the polygon p (n, >= 2) in its first two coordinates (vertices in order)."""
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))))


def support_points(points: np.ndarray, n: int = 4) -> np.ndarray:
    """``n`` points (n, 3) spanning the support of a sole from its contact points (m, 3) in the foot
    frame: the vertices of their convex hull in the sole plane (x, y), the ``n`` of largest area
    when there are more, the first ones repeated when there are fewer. Forces at these points keep
    the centre of pressure inside the hull of the real contacts (never outside it)."""
    if len(points) == 0:
        raise ValueError("support_points: no contact points")
    idx = _hull(points[:, :2]) if len(points) > 2 else np.arange(len(points))
    if len(idx) > n:  # the n hull vertices of largest area (few vertices: exhaustive)
        from itertools import combinations

        idx = np.array(max(combinations(idx.tolist(), n), key=lambda c: _area(points[list(c)])))
    out = points[idx]
    if len(out) < n:
        out = np.vstack([out, np.repeat(out[-1:], n - len(out), axis=0)])
    return out


class UnevenSupport:
    """Per tick, the stance soles' contact points for the torque QP on an uneven floor: a sole that
    touches a block gets the :func:`support_points` of its MuJoCo contacts (floor and blocks, in the
    foot frame) written into ``humanoid.sole_points[side]`` (in place; the QP reads them every tick),
    any other sole its flat contact points. Declared: the contact points come from the simulator (a
    perfect estimate of where the sole touches, as the floating-base estimate is), not from a sensor."""

    def __init__(self, humanoid, min_area: float = 0.0) -> None:
        self.h = humanoid
        self.min_area = min_area  # [m^2] a smaller support hull (a sole on a block's edge) keeps the flat points
        self.flat = [p.copy() for p in humanoid.sole_points]
        self.floor = humanoid.floor
        self.on_block = [False, False]
        self.ticks_on_block = [0, 0]

    def update(self, stance) -> None:
        h = self.h
        m, d = h.model, h.data
        for side in (0, 1):
            pts = None
            if stance[side] and d.ncon:
                con = d.contact
                b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
                foot = h.foot_bodies[side]
                sel = ((b1 == foot) & (b2 == 0)) | ((b2 == foot) & (b1 == 0))
                other = np.where(b1 == foot, con.geom2, con.geom1)
                if np.any(sel & (other != self.floor)):  # this sole touches a block
                    R = d.xmat[foot].reshape(3, 3)
                    pts = (con.pos[sel] - d.xpos[foot]) @ R
            if pts is not None:
                sp = support_points(pts, len(self.flat[side]))
                if self.min_area > 0.0 and _area(sp) < self.min_area:
                    pts = None
            if pts is not None:
                h.sole_points[side][:] = sp
                self.ticks_on_block[side] += 1
            elif self.on_block[side]:
                h.sole_points[side][:] = self.flat[side]
            self.on_block[side] = pts is not None
