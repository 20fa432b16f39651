"""Fig. 5: several walks overlaid (e.g. the four strategy presets under the same push).

Rows: DCM error, control ZMP, step-position change, DCM-offset change, step-time change, hip
acceleration (the rows of :mod:`dcmpc.plots.response` except the push force, which is the same in
every run and is drawn as a band); columns x (sagittal) and y (lateral). Every run has its own
colour; the support phases of the first run are shaded (left foot yellow, right grey) and the push
interval is marked in red.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import style
from .response import ROWS, shade_support

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result

OVERLAY_ROWS = [row for row in ROWS if not row.channels[0].startswith("push_force")]
#: run colours in order (the four Fig. 5 presets: ankle, hip, step position, step timing)
RUN_COLOURS = ("#2a9d3c", "#9467bd", "#1f5fbf", "#17becf", "#e67e22", "#d62728", "#7f7f7f", "#bcbd22")

Runs = Union[Mapping[str, "Result"], Sequence[Tuple[str, "Result"]]]


def _push_interval(result: "Result") -> Optional[Tuple[float, float]]:
    f = np.hypot(result["push_force_x"], result["push_force_y"])
    on = np.flatnonzero(f > 0)
    if not len(on):
        return None
    h = result.scenario.simulation["tick"]
    return float(result.t[on[0]]), float(result.t[on[-1]] + h)


def overlay_figure(runs: Runs, *, time_window: Optional[Tuple[float, float]] = None,
                   title: Optional[str] = None) -> Figure:
    """Build the overlay (a Figure with an Agg canvas).

    Args:
        runs: label -> Result (or a sequence of (label, Result)), drawn in that order.
        time_window: (start, end) [s] of the time axis; None: 0.5 s before the first run's push to
            2.0 s after it (the whole walk when there is no push).
    """
    items = list(runs.items()) if isinstance(runs, Mapping) else list(runs)
    if not items:
        raise ValueError("runs: need at least one (label, Result)")
    first = items[0][1]
    push = _push_interval(first)
    if time_window is None:
        t_end = float(first.t[-1]) if len(first.t) else 1.0
        time_window = (max(0.0, push[0] - 0.5), min(t_end, push[0] + 2.0)) if push else (0.0, t_end)
    lo, hi = time_window
    if not hi > lo:
        raise ValueError(f"time_window: end must be > start, got {time_window!r}")

    fig = Figure(figsize=(13.0, 2.0 * len(OVERLAY_ROWS) + 1.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(OVERLAY_ROWS), 2, sharex=True)
    for i, row in enumerate(OVERLAY_ROWS):
        for j in range(2):
            ax = axes[i, j]
            shade_support(ax, first.t, first["support"], first.scenario.simulation["tick"])
            if push:
                ax.axvspan(*push, color=style.PUSH, alpha=0.18, lw=0, zorder=1)
            ax.axhline(0.0, color=style.MUTED, lw=0.6, zorder=1)
            for k, (label, r) in enumerate(items):
                ax.plot(r.t, r[row.channels[j]] * row.scale, color=RUN_COLOURS[k % len(RUN_COLOURS)], lw=1.4,
                        zorder=3 + k, label=label)
            if row.foot_limits:
                half = 0.5 * first.scenario.robot[row.foot_limits[j]]
                for sign in (-1, 1):
                    ax.axhline(sign * half, color=style.LIMIT, lw=0.8, ls="--", zorder=2)
            ax.set_ylabel(f"{row.symbols[j]} [{row.unit}]", fontsize=9.5)
            ax.text(0.006, 0.94, row.label, transform=ax.transAxes, ha="left", va="top", fontsize=8.5, color="0.3",
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8), zorder=10)
            ax.grid(True, axis="y", color="0.9", lw=0.6, zorder=0)
            ax.tick_params(labelsize=8.5)
            ax.set_xlim(lo, hi)
            if i == 0:
                ax.set_title("sagittal (x)" if j == 0 else "lateral (y)", fontsize=11.5, fontweight="bold")
        axes[-1, 0].set_xlabel("time [s]", fontsize=10)
        axes[-1, 1].set_xlabel("time [s]", fontsize=10)
    handles = [Line2D([], [], color=RUN_COLOURS[k % len(RUN_COLOURS)], lw=1.8,
                      label=f"{label} ({r.outcome()}, max |ξ_err| {100 * r.core_summary['max_dcm_error_m']:.1f} cm)")
               for k, (label, r) in enumerate(items)]
    handles += [Patch(color=style.LEFT_FOOT, alpha=0.5, label=f"left-foot support (phases of the '{items[0][0]}' run)"),
                Patch(color=style.RIGHT_FOOT, alpha=0.5, label=f"right-foot support (phases of the '{items[0][0]}' run)")]
    if push:
        handles.append(Patch(color=style.PUSH, alpha=0.3, label="push"))
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8.5, frameon=False)
    fig.suptitle(title or "Strategies selected by the weights: runs overlaid (Fig. 5)", fontsize=13, fontweight="bold")
    return fig
