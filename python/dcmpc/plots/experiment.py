"""Fig. 8: the experiment-preset walk under the measured-style push, with the solve times.

Left column (time series, support phases shaded): push force, DCM error (x, y), control ZMP
(x, y, with the foot edges), step-position change (x, y), step-time change, and the solve time of
every controller call [µs]. Right column: the solve-time histogram with our median, mean and 99th
percentile beside the paper's 124.8 µs mean (Sec. V, on the robot's PC with qpSWIFT; ours is this
machine, so the comparison is of orders of magnitude, not of hardware). The histogram spans up to
max(3 × p99, 1.3 × 124.8 µs); calls beyond are counted in the panel (the first call, which
allocates, is typically one of them).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Dict, Optional

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import style
from .response import shade_support

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result

PAPER_MEAN_SOLVE_US = 124.8  # paper Sec. V: 1.248e-4 s average NMPC solve time on the robot

_BOX = dict(boxstyle="round,pad=0.3", fc="white", ec="0.8", alpha=0.92)


def solve_time_stats(result: "Result") -> Dict[str, Optional[float]]:
    """Median, mean, 99th percentile and max of the solve time over the controller calls [µs]
    (None without calls), plus the number of calls."""
    calls = result.controller_calls()
    t = np.asarray(result["solve_time_us"])[calls]
    if not len(t):
        return {"calls": 0, "median": None, "mean": None, "p99": None, "max": None}
    return {"calls": int(len(t)), "median": float(np.median(t)), "mean": float(np.mean(t)),
            "p99": float(np.percentile(t, 99)), "max": float(np.max(t))}


def experiment_figure(result: "Result", *, title: Optional[str] = None,
                      paper_mean_us: float = PAPER_MEAN_SOLVE_US) -> Figure:
    """Build the Fig.-8 figure for a walk (a Figure with an Agg canvas)."""
    fig = Figure(figsize=(14.0, 12.0), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(6, 2, width_ratios=[2.6, 1.0])
    rows = [fig.add_subplot(grid[0, 0])]
    for i in range(1, 6):
        rows.append(fig.add_subplot(grid[i, 0], sharex=rows[0]))
    hist = fig.add_subplot(grid[1:, 1])
    info = fig.add_subplot(grid[0, 1])
    info.axis("off")

    t = result.t
    h = result.scenario.simulation["tick"]
    f = np.hypot(result["push_force_x"], result["push_force_y"])
    on = np.flatnonzero(f > 0)
    if len(on):
        lo, hi = max(0.0, t[on[0]] - 0.6), min(t[-1], t[on[-1]] + 2.0)
    else:
        lo, hi = 0.0, float(t[-1]) if len(t) else 1.0
    for ax in rows:
        shade_support(ax, t, result["support"], h)
        ax.axhline(0.0, color=style.MUTED, lw=0.6, zorder=1)
        ax.grid(True, axis="y", color="0.9", lw=0.6, zorder=0)
        ax.tick_params(labelsize=8.5)
        ax.set_xlim(lo, hi)
    for ax in rows[:-1]:
        ax.tick_params(labelbottom=False)

    X, Y = style.DCM, style.PUSH
    rows[0].plot(t, result["push_force_x"], color=X, lw=1.4, label="$F_x$")
    rows[0].plot(t, result["push_force_y"], color=Y, lw=1.0, ls="--", label="$F_y$")
    if len(on):
        k = on[np.argmax(f[on])]
        ix, iy = result.core_summary["applied_impulse_Ns"]
        rows[0].annotate(f"peak {f[k]:.1f} N, {h * (on[-1] - on[0] + 1):.3f} s with F > 0, applied impulse "
                         f"{np.hypot(ix, iy):.1f} N·s",
                         (t[k], f[k]), xytext=(12, -4), textcoords="offset points", fontsize=8.5, va="top")
    rows[0].set_ylabel("push force [N]", fontsize=9.5)
    for ax, (cx, cy, label) in zip(rows[1:4], [("dcm_error_x", "dcm_error_y", "DCM error ξ_err [m]"),
                                               ("zmp_offset_x", "zmp_offset_y", "control ZMP p_c [m]"),
                                               ("step_position_change_x", "step_position_change_y",
                                                "step position δu [m]")]):
        ax.plot(t, result[cx], color=X, lw=1.4, label="x")
        ax.plot(t, result[cy], color=Y, lw=1.2, label="y")
        ax.set_ylabel(label, fontsize=9.5)
    for key, colour in (("foot_length", X), ("foot_width", Y)):
        half = 0.5 * result.scenario.robot[key]
        for sign in (-1, 1):
            rows[2].axhline(sign * half, color=colour, lw=0.8, ls=":", zorder=2)
    rows[4].plot(t, result["step_time_change"], color=style.SIGNAL, lw=1.4)
    rows[4].set_ylabel("step time δT [s]", fontsize=9.5)

    calls = result.controller_calls()
    st = np.asarray(result["solve_time_us"])
    stats = solve_time_stats(result)
    rows[5].plot(t[calls], st[calls], color=style.SIGNAL, lw=0.6)
    rows[5].axhline(paper_mean_us, color=style.PUSH, lw=1.0, ls="--")
    if stats["p99"] is not None:
        rows[5].set_ylim(0.0, max(3.0 * stats["p99"], 1.3 * paper_mean_us))
    rows[5].set_ylabel("solve time [µs]", fontsize=9.5)
    rows[5].set_xlabel("time [s]", fontsize=10)
    rows[1].legend(loc="upper right", fontsize=8.5, frameon=False, ncol=2)
    rows[0].legend(loc="upper right", fontsize=8.5, frameon=False, ncol=2)

    if stats["calls"]:
        data = st[calls]
        top = max(3.0 * stats["p99"], 1.3 * paper_mean_us)
        shown = data[data <= top]
        hist.hist(shown, bins=60, range=(0.0, top), color="0.55", ec="white", lw=0.3, zorder=2)
        marks = [("median", stats["median"], style.DCM, "-"), ("mean", stats["mean"], style.COM, "-"),
                 ("p99", stats["p99"], "#e67e22", "-"), ("paper mean", paper_mean_us, style.PUSH, "--")]
        for name, value, colour, ls in marks:
            hist.axvline(value, color=colour, lw=1.6, ls=ls, zorder=3)
        hist.legend(handles=[Line2D([], [], color=c, ls=ls, lw=1.6, label=f"{n} {v:.1f} µs")
                             for n, v, c, ls in marks], loc="upper right", fontsize=8.5, frameon=True, framealpha=0.9)
        beyond = int(np.sum(data > top))
        if beyond:
            note = f"{beyond} of {len(data)} calls > {top:.0f} µs\nnot shown (max {stats['max']:.0f} µs)"
            hist.text(0.98, 0.55, note, transform=hist.transAxes, ha="right", va="top", fontsize=8, color="0.3",
                      bbox=_BOX, zorder=5)
        hist.set_yscale("log")
    else:
        hist.text(0.5, 0.5, "no controller calls", transform=hist.transAxes, ha="center", color=style.MUTED)
    hist.set_xlabel("solve time per controller call [µs]", fontsize=9.5)
    hist.set_ylabel("calls", fontsize=9.5)
    hist.set_title("solve-time histogram", fontsize=11, fontweight="bold", loc="left")
    hist.grid(True, color="0.92", lw=0.6, zorder=0)
    hist.tick_params(labelsize=8.5)

    lines = [f"controller: {result.controller}  ({result.outcome()})",
             f"max |ξ_err|: {100 * result.core_summary['max_dcm_error_m']:.1f} cm",
             f"controller calls: {stats['calls']} (every "
             f"{1000 * result.scenario.simulation['control_period']:g} ms)"]
    if stats["calls"]:
        lines += [f"solve time: median {stats['median']:.1f} µs, mean {stats['mean']:.1f} µs,",
                  f"  p99 {stats['p99']:.1f} µs, max {stats['max']:.0f} µs",
                  f"paper (robot PC, qpSWIFT): mean {paper_mean_us:g} µs",
                  f"ours / paper (mean): {stats['mean'] / paper_mean_us:.2f}"]
    info.text(0.0, 1.0, "\n".join(lines), transform=info.transAxes, ha="left", va="top", fontsize=8.5,
              family="monospace", bbox=_BOX)
    fig.legend(handles=[Patch(color=style.LEFT_FOOT, alpha=0.5, label="left-foot support"),
                        Patch(color=style.RIGHT_FOOT, alpha=0.5, label="right-foot support"),
                        Line2D([], [], color=style.PUSH, ls="--",
                               label=f"paper mean solve time ({paper_mean_us:g} µs)")],
               loc="outside lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(title or "Experiment preset under the measured-style push (Fig. 8)", fontsize=13, fontweight="bold")
    return fig
