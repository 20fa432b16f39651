"""Fig.-3-style response of one walk: what the push did and how the controller reacted.

Layout: a top view of the walk (footholds, COM and DCM paths, push arrow) above two columns of
time series, x (sagittal) left and y (lateral) right: push force, DCM error, control ZMP (foot
limits dashed), step-position change, DCM-offset change, step-time change and hip acceleration
(pitch for x, roll for y, in deg/s^2). Support phases are shaded: left foot yellow, right foot grey.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, Patch, Rectangle

from . import style

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result

_LABEL_BOX = dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8)


@dataclass(frozen=True)
class Row:
    """One row of time series: the x channel in the left column, the y channel in the right."""

    label: str
    unit: str
    channels: Tuple[str, str]
    symbols: Tuple[str, str]
    scale: float = 1.0          # channel unit -> plotted unit
    same_y_range: bool = True   # both columns share the y range (comparable magnitudes)
    foot_limits: Optional[Tuple[str, str]] = None  # robot keys whose half is drawn as +-limit (x, y)


ROWS = [
    Row("push force", "N", ("push_force_x", "push_force_y"), ("$F_x$", "$F_y$")),
    Row("DCM error", "m", ("dcm_error_x", "dcm_error_y"), (r"$\xi^{err}_x$", r"$\xi^{err}_y$")),
    Row("control ZMP", "m", ("zmp_offset_x", "zmp_offset_y"), ("$p_{c,x}$", "$p_{c,y}$"), same_y_range=False,
        foot_limits=("foot_length", "foot_width")),
    Row("step-position change", "m", ("step_position_change_x", "step_position_change_y"),
        (r"$\delta u_x$", r"$\delta u_y$")),
    Row("DCM-offset change", "m", ("dcm_offset_change_x", "dcm_offset_change_y"), (r"$\delta b_x$", r"$\delta b_y$")),
    Row("step-time change", "s", ("step_time_change", "step_time_change"), (r"$\delta T$", r"$\delta T$"),
        same_y_range=False),
    Row("hip acceleration", "deg/s²", ("hip_accel_pitch", "hip_accel_roll"),
        (r"$\ddot\theta_{pitch}$", r"$\ddot\theta_{roll}$"), scale=style.RAD_TO_DEG, same_y_range=False),
]


def response_figure(result: "Result") -> Figure:
    """Build the figure for a :class:`~dcmpc.result.Result` (returns a Figure with an Agg canvas)."""
    fig = Figure(figsize=(13.0, 15.5), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1 + len(ROWS), 2, height_ratios=[2.8] + [1.0] * len(ROWS))
    top = fig.add_subplot(grid[0, :])
    axes = np.empty((len(ROWS), 2), dtype=object)
    for i in range(len(ROWS)):
        for j in range(2):
            share = axes[0, 0] if i or j else None
            axes[i, j] = fig.add_subplot(grid[1 + i, j], sharex=share)

    _time_series(result, axes)
    _top_view(result, top)
    fig.suptitle(_title(result), fontsize=13, fontweight="bold")
    return fig


# --------------------------------------------------------------------------------------------- titles


def _push_text(result: "Result") -> str:
    sc = result.scenario
    p = sc.push
    when = f"step {p['step']} + {p['time']:.2f} s"
    if not sc.has_push():
        return "no push"
    if sc.profile is not None:
        ix, iy = sc.nominal_impulse()
        return f"profile push (peak {sc.profile.peak():.0f} N, nominal impulse {math.hypot(ix, iy):.1f} N·s) at {when}"
    fx, fy = p["force"]
    ix, iy = sc.nominal_impulse()
    return f"push ({fx:g}, {fy:g}) N for {p['duration']:g} s (nominal impulse {math.hypot(ix, iy):.1f} N·s) at {when}"


def _plant_text(result: "Result") -> str:
    """The simulated plant: the LIPFM, or what a full-body run says it was (MuJoCo and its model)."""
    plant = result.core_summary.get("plant")
    if not plant:
        return "LIPFM"
    model = result.core_summary.get("model") or result.core_summary.get("robot")
    return "MuJoCo full body" + (f" ({model})" if model else "") if "mujoco" in str(plant).lower() else str(plant)


def _title(result: "Result") -> str:
    return (f"{_plant_text(result)} · controller '{result.controller}' · {_push_text(result)} · {result.outcome()} "
            f"(max |ξ_err| = {100 * result.core_summary['max_dcm_error_m']:.1f} cm)")


# --------------------------------------------------------------------------------------------- time series


def shade_support(ax, t: np.ndarray, support: np.ndarray, tick: float) -> None:
    """Shade the single-support intervals of a walk in the colour of the support foot."""
    for a, b, value in style.runs(support):
        color = style.foot_color(value)
        if color is not None:
            ax.axvspan(t[a], t[b - 1] + tick, color=color, alpha=style.SUPPORT_ALPHA, lw=0, zorder=0)


def _time_series(result: "Result", axes: np.ndarray) -> None:
    tick = result.scenario.simulation["tick"]
    t_end = (result.t[-1] + tick) if len(result.t) else 1.0
    push_start = result.core_summary.get("push_start_time_s")
    for i, row in enumerate(ROWS):
        for j in range(2):
            ax = axes[i, j]
            _panel(ax, result, row, j, push_start)
            ax.set_xlim(0.0, t_end)
            if i < len(ROWS) - 1:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("time [s]", fontsize=10)
            if i == 0:
                ax.set_title(("sagittal (x)" if j == 0 else "lateral (y)"), fontsize=11.5, fontweight="bold")
        if row.same_y_range:
            lo = min(axes[i, 0].get_ylim()[0], axes[i, 1].get_ylim()[0])
            hi = max(axes[i, 0].get_ylim()[1], axes[i, 1].get_ylim()[1])
            for j in range(2):
                axes[i, j].set_ylim(lo, hi)
    _support_legend(axes[0, 0].figure, push_start is not None)


def _panel(ax, result: "Result", row: Row, j: int, push_start: Optional[float]) -> None:
    """One time-series panel: support shading, the signal, limits, labels."""
    t = result.t
    shade_support(ax, t, result["support"], result.scenario.simulation["tick"])
    y = result[row.channels[j]] * row.scale
    is_force = row.channels[j].startswith("push_force")
    ax.axhline(0.0, color=style.MUTED, lw=0.6, zorder=1)
    ax.plot(t, y, color=style.PUSH if is_force else style.SIGNAL, lw=1.3, zorder=3)
    if push_start is not None and not is_force:
        ax.axvline(push_start, color=style.PUSH, lw=0.8, ls=":", zorder=2)
    if row.foot_limits:
        half = 0.5 * result.scenario.robot[row.foot_limits[j]]
        for sign in (-1, 1):
            ax.axhline(sign * half, color=style.LIMIT, lw=0.9, ls="--", zorder=2)
        # double support may use both feet, so the data can exceed the single-foot limits
        lim = max(1.35 * half, 1.1 * float(np.max(np.abs(y), initial=0.0)), 0.01)
        ax.set_ylim(-lim, lim)
        if result.controller == "baseline" and row.channels[j].startswith("zmp_offset"):
            _stage1_overlay(ax, result, j, lim)
    if not np.any(y):
        note = "no push force" if is_force else f"not used by '{result.controller}'"
        ax.text(0.5, 0.62, note, transform=ax.transAxes, ha="center", va="center", color=style.MUTED, fontsize=9,
                style="italic", bbox=_LABEL_BOX, zorder=4)
    shared = j == 1 and row.channels[0] == row.channels[1]
    ax.text(0.006, 0.94, row.label + (" (one δT for both axes)" if shared else ""), transform=ax.transAxes,
            ha="left", va="top", fontsize=8.5, color="0.3", bbox=_LABEL_BOX, zorder=4)
    ax.set_ylabel(f"{row.symbols[j]} [{row.unit}]", fontsize=10)
    ax.tick_params(labelsize=8.5)
    ax.grid(True, axis="y", color="0.9", lw=0.6, zorder=0)


def _stage1_overlay(ax, result: "Result", j: int, lim: float) -> None:
    """baseline: the stage-1 control ZMP before saturation (channel unsaturated_zmp_offset), clipped to the panel."""
    channel = ("unsaturated_zmp_offset_x", "unsaturated_zmp_offset_y")[j]
    if channel not in result.channels:
        return
    raw = np.clip(result[channel], -lim, lim)
    ax.plot(result.t, raw, color=style.SIGNAL, lw=0.9, ls="--", alpha=0.6, zorder=2,
            label="stage-1 law before saturation (clipped)")
    ax.legend(loc="lower right", fontsize=7.5, frameon=False)


def _support_legend(fig: Figure, with_push: bool) -> None:
    handles = [Patch(color=style.LEFT_FOOT, alpha=0.5, label="left-foot support"),
               Patch(color=style.RIGHT_FOOT, alpha=0.5, label="right-foot support"),
               Line2D([], [], color=style.LIMIT, ls="--", label="foot edge (±l/2)")]
    if with_push:
        handles.append(Line2D([], [], color=style.PUSH, ls=":", label="push start"))
    fig.legend(handles=handles, loc="outside lower center", fontsize=9, ncol=len(handles), frameon=False)


# --------------------------------------------------------------------------------------------- top view


def _foot_sides(n_phases: int, first_swing_left: bool) -> List[Optional[str]]:
    """Support foot of every phase: None (double support), 'left' or 'right' (footstep_plan.cpp)."""
    sigma = 1 if first_swing_left else -1
    sides: List[Optional[str]] = [None] * n_phases
    for j in range(1, n_phases - 1):
        sign = sigma if j % 2 == 0 else -sigma
        sides[j] = "left" if sign > 0 else "right"
    return sides


def _feet(footholds: np.ndarray, sides: List[Optional[str]]) -> List[Tuple[np.ndarray, str, int]]:
    """Every foot placement: (position, side, phase in which it is placed; 0 = at rest)."""
    n = len(footholds)
    other = {"left": "right", "right": "left"}
    first = sides[1]
    feet = [(2 * footholds[0] - footholds[1], other[first], 0)]  # the first swing foot at rest
    feet.append((footholds[1], first, 0))
    for j in range(2, n - 1):
        feet.append((footholds[j], sides[j], j))
    feet.append((2 * footholds[n - 1] - footholds[n - 2], other[sides[n - 2]], n - 1))  # closing foot
    return feet


def _phase_headings(result: "Result", n_phases: int):
    """phase -> Rectangle keywords rotating a sole to the heading the walk logged in that phase
    (``frame_yaw``: the support foot's, the feet's mean in double support); {} on a straight walk."""
    if "frame_yaw" not in result.channels or not np.any(result["frame_yaw"] != 0.0):
        return lambda phase: {}
    phases, yaws = result["phase"], result["frame_yaw"]
    heading = np.zeros(n_phases)
    for j in range(n_phases):
        k = np.flatnonzero(phases == j)
        heading[j] = yaws[k[0]] if len(k) else (heading[j - 1] if j else 0.0)
    return lambda phase: {"angle": float(np.degrees(heading[min(phase, n_phases - 1)])), "rotation_point": "center"}


def _top_view(result: "Result", ax) -> None:
    sc = result.scenario
    length, width = sc.robot["foot_length"], sc.robot["foot_width"]
    sides = _foot_sides(len(result.footholds), sc.gait["first_swing"] == "left")
    reached = len(result.core_summary.get("phase_start_times_s", []))  # phases that started
    colors = {"left": style.LEFT_FOOT, "right": style.RIGHT_FOOT}
    yaw = _phase_headings(result, len(result.footholds))  # a turning walk: soles drawn at their heading

    for pos, side, phase in _feet(result.nominal_footholds, sides):
        ax.add_patch(Rectangle((pos[0] - length / 2, pos[1] - width / 2), length, width, fill=False,
                               ec=colors[side], lw=1.2, ls="--", zorder=2, **yaw(phase)))
    for pos, side, phase in _feet(result.footholds, sides):
        if phase < reached:
            ax.add_patch(Rectangle((pos[0] - length / 2, pos[1] - width / 2), length, width,
                                   fc=(*colors[side], 0.55), ec=colors[side], lw=1.2, zorder=3, **yaw(phase)))
            ax.plot(*pos, marker="+", color="0.3", ms=5, zorder=4)

    ax.plot(result["com_x"], result["com_y"], color=style.COM, lw=1.6, zorder=5, label="COM")
    ax.plot(result["dcm_x"], result["dcm_y"], color=style.DCM, lw=1.1, zorder=5, alpha=0.85, label="DCM")

    push_start = result.core_summary.get("push_start_time_s")
    if push_start is not None:
        k = int(np.searchsorted(result.t, push_start - 1e-9))
        k = min(k, len(result.t) - 1)
        fx = result["push_force_x"][k:]
        fy = result["push_force_y"][k:]
        active = np.flatnonzero((fx != 0) | (fy != 0))
        if len(active):
            direction = np.array([fx[active[0]], fy[active[0]]])
            direction /= np.linalg.norm(direction)
            tip = np.array([result["com_x"][k], result["com_y"][k]])
            tail = tip - 0.16 * direction
            ax.add_patch(FancyArrowPatch(tuple(tail), tuple(tip), arrowstyle="-|>", mutation_scale=18,
                                         color=style.PUSH, lw=2.2, zorder=7))
            nx, ny = result.scenario.nominal_impulse()
            ix, iy = result.core_summary["applied_impulse_Ns"]
            ax.update_datalim([tuple(tail)])
            # label beside the middle of the arrow (perpendicular to it), so it never covers the arrow
            normal = np.array([-direction[1], direction[0]])
            if normal[1] < 0 or (normal[1] == 0 and normal[0] < 0):
                normal = -normal
            ax.annotate(f"push at {push_start:.2f} s\nnominal {math.hypot(nx, ny):.1f} N·s\n"
                        f"applied {math.hypot(ix, iy):.2f} N·s", xy=tuple(0.5 * (tail + tip)),
                        xytext=tuple(10 * normal), textcoords="offset points",
                        ha="center" if abs(normal[0]) < 0.4 else ("left" if normal[0] > 0 else "right"),
                        va="bottom" if normal[1] > 0.4 else "center", color=style.PUSH, fontsize=9, zorder=8,
                        bbox=_LABEL_BOX)
    if result.core_summary["fell"]:
        x, y = result["com_x"][-1], result["com_y"][-1]
        ax.plot(x, y, marker="X", color=style.PUSH, ms=11, zorder=8)
        ax.annotate(f"fell at {result.core_summary['fall_time_s']:.2f} s", (x, y), xytext=(8, -4),
                    textcoords="offset points", color=style.PUSH, fontsize=9, fontweight="bold")

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]", fontsize=10)
    ax.set_ylabel("y [m]", fontsize=10)
    ax.set_title("top view", fontsize=11.5, fontweight="bold", loc="left")
    ax.grid(True, color="0.92", lw=0.6, zorder=0)
    ax.tick_params(labelsize=8.5)
    handles = [Line2D([], [], color=style.COM, lw=1.6, label="COM"),
               Line2D([], [], color=style.DCM, lw=1.1, label="DCM"),
               Patch(fc=(*style.LEFT_FOOT, 0.55), ec=style.LEFT_FOOT, label="left foot (actual)"),
               Patch(fc=(*style.RIGHT_FOOT, 0.55), ec=style.RIGHT_FOOT, label="right foot (actual)"),
               Patch(fill=False, ec="0.45", ls="--", label="nominal foothold")]
    ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8.5, frameon=False, ncol=5,
              borderaxespad=0.2)
    ax.autoscale_view()
