"""``dcmpc gap``'s figure: a controller's walk over the ceiling's plan at one map point.

Columns x (sagittal) and y (lateral); rows: CMP, hip CMP shift (J theta''/(m g)), control-ZMP offset from
the reference ZMP (ankle), footholds (relative to the nominal plan, at each touchdown), DCM deviation from
the unpushed walk; a last row with the step durations of both and the controller's DCM-offset change
(delta b, the slack the ceiling does not have). Time is since the push start; the walk's curves are solid,
the plan's dashed.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

WALK, PLAN = "#1f5fbf", "#d62728"


def gap_figure(out: Dict[str, Any], path: Optional[str] = None) -> Figure:
    """Figure of :func:`dcmpc.experiments.gap.gap`'s result (``path``: also write it, .png or .svg)."""
    s, se = out["summary"], out["series"]
    fig = Figure(figsize=(11.0, 13.0))
    FigureCanvasAgg(fig)
    axs = fig.subplots(6, 2, sharex=False)
    tw, tc = se["controller_t_s"], se["ceiling_t_s"]
    t_end = min(float(tc[-1]) if len(tc) else 3.0, 3.0)
    rows = [("cmp", "CMP [m]"), ("hip_cmp", "hip CMP shift [m]"), ("zmp_offset", "ZMP offset (ankle) [m]")]
    for c, name in enumerate("xy"):
        for r, (key, label) in enumerate(rows):
            ax = axs[r, c]
            ax.plot(tw, se[f"controller_{key}_{name}"], color=WALK, lw=1.0, label="controller")
            ax.plot(tc, se[f"ceiling_{key}_{name}"], color=PLAN, lw=1.0, ls="--", label="ceiling plan")
            if key == "cmp":
                ax.plot(tc, se[f"ceiling_zmp_ref_{name}"], color="0.6", lw=0.8, ls=":", label="ceiling footing")
            ax.set_ylabel(label)
        ax = axs[3, c]
        nominal = np.array(s["nominal_footholds_m"])
        for who, colour, marker in (("controller", WALK, "o"), ("ceiling", PLAN, "s")):
            feet = np.array(s[f"{who}_footholds_m"])
            touch = [0.0] + list(s[f"{who}_touchdown_s"])
            n = min(len(feet), len(touch), len(nominal))
            if n:
                ax.plot(touch[:n], feet[:n, c] - nominal[:n, c], marker=marker, color=colour, ls="-", lw=0.8,
                        label=who)
        ax.set_ylabel("foothold - nominal [m]")
        ax = axs[4, c]
        ax.plot(tw, se[f"controller_dcm_deviation_{name}"], color=WALK, lw=1.0)
        ax.plot(tc, se[f"ceiling_dcm_deviation_{name}"], color=PLAN, lw=1.0, ls="--")
        ax.set_ylabel("DCM - unpushed [m]")
        for r in range(5):
            axs[r, c].set_xlim(0.0, t_end)
            axs[r, c].grid(alpha=0.3)
        axs[0, c].set_title(f"{name} ({'sagittal' if name == 'x' else 'lateral'})")
    ax = axs[5, 0]
    dw, dc = s["controller_step_durations_s"], s["ceiling_step_durations_s"]
    n = max(len(dw), len(dc))
    idx = np.arange(n)
    ax.bar(idx[:len(dw)] - 0.2, dw, width=0.4, color=WALK, label="controller")
    ax.bar(idx[:len(dc)] + 0.2, dc, width=0.4, color=PLAN, label="ceiling plan")
    ax.set_xlabel(f"step (0 = the pushed step {s['step']})")
    ax.set_ylabel("step duration [s]")
    ax.legend(fontsize=8)
    ax = axs[5, 1]
    for name, ls in (("x", "-"), ("y", "--")):
        ax.plot(tw, se[f"controller_dcm_offset_change_{name}"], color=WALK, ls=ls, lw=1.0, label=f"delta b {name}")
    ax.set_xlim(0.0, t_end)
    ax.set_xlabel("time since the push start [s]")
    ax.set_ylabel("controller delta b [m]")
    ax.legend(fontsize=8)
    axs[0, 0].legend(fontsize=8, loc="best")
    for c in range(2):
        axs[4, c].set_xlabel("time since the push start [s]")
    d = s["direction"]
    fig.suptitle(f"push ({d[0]:g}, {d[1]:g}) x {s['force_N']:.0f} N at {s['time_s']:g} s of step {s['step']}: "
                 f"controller {s['walk_outcome']}"
                 + (f" (max {s['controller_max_force_N']:.0f} N)" if s["controller_max_force_N"] is not None else "")
                 + ", "
                 f"ceiling {s['ceiling_max_force_N']:.1f} N", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    if path is not None:
        from . import save

        save(fig, path)
    return fig
