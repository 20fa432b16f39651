"""Top view of a turning walk (Fig. 3 style): every foot placement as the rotated sole where the
foot landed (from the log's foot positions and headings), the COM and DCM paths, the push arrow."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, Patch, Polygon

from . import style

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result


def placements(result: "Result", side: str) -> List[Tuple[float, float, float]]:
    """(x, y, yaw) of every stance of one foot: the start and each landing (z back to 0 after a swing)."""
    x, y, z = result[f"{side}_foot_x"], result[f"{side}_foot_y"], result[f"{side}_foot_z"]
    yaw = result[f"{side}_foot_yaw"]
    out = [(float(x[0]), float(y[0]), float(yaw[0]))]
    swinging = False
    for k in range(len(x)):
        if z[k] > 1e-6:
            swinging = True
        elif swinging:
            swinging = False
            out.append((float(x[k]), float(y[k]), float(yaw[k])))
    return out


def _sole(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2],
                        [-length / 2, width / 2]])
    return corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def turning_top_view_figure(result: "Result", *, title: Optional[str] = None) -> Figure:
    """The walk seen from above: rotated soles (left yellow, right grey), COM, DCM, push."""
    fig = Figure(figsize=(7.5, 6.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    length = max(result.scenario.robot["foot_length"], 0.02)
    width = max(result.scenario.robot["foot_width"], 0.02)
    colors = {"left": style.LEFT_FOOT, "right": style.RIGHT_FOOT}
    for side in ("left", "right"):
        for x, y, yaw in placements(result, side):
            ax.add_patch(Polygon(_sole(x, y, yaw, length, width), closed=True, fc=(*colors[side], 0.55),
                                 ec=colors[side], lw=1.0, zorder=3))
    ax.plot(result["com_x"], result["com_y"], color=style.COM, lw=1.6, zorder=5)
    ax.plot(result["dcm_x"], result["dcm_y"], color=style.DCM, lw=1.1, alpha=0.85, zorder=5)
    fx, fy = result["push_force_x"], result["push_force_y"]
    active = np.flatnonzero((fx != 0) | (fy != 0))
    if len(active):
        k = int(active[0])
        d = np.array([fx[k], fy[k]])
        force = float(np.linalg.norm(d))
        d /= force
        tip = np.array([result["com_x"][k], result["com_y"][k]])
        tail = tip - 0.25 * d
        ax.add_patch(FancyArrowPatch(tuple(tail), tuple(tip), arrowstyle="-|>", mutation_scale=18, color=style.PUSH,
                                     lw=2.2, zorder=7))
        ax.annotate(f"{force:.0f} N at {result.t[k]:.2f} s", xy=tuple(tail), xytext=(-6, 6),
                    textcoords="offset points", ha="right", color=style.PUSH, fontsize=9, zorder=8)
        ax.update_datalim([tuple(tail)])
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="0.92", lw=0.6, zorder=0)
    ax.set_title(title or "top view", fontsize=11, loc="left")
    ax.legend(handles=[Line2D([], [], color=style.COM, lw=1.6, label="COM"),
                       Line2D([], [], color=style.DCM, lw=1.1, label="DCM"),
                       Patch(fc=(*style.LEFT_FOOT, 0.55), ec=style.LEFT_FOOT, label="left foot"),
                       Patch(fc=(*style.RIGHT_FOOT, 0.55), ec=style.RIGHT_FOOT, label="right foot")],
              loc="best", fontsize=8.5, frameon=False)
    return fig
