"""``dcmpc fullbody map``'s figure: the largest recovered push of the full body and of the LIPFM with the
same robot parameters, per push direction (one panel each) against the push timing, in one figure;
the full body's share of the LIPFM's push is written at each point."""
from __future__ import annotations

from typing import Any, Dict

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

FULLBODY, LIPFM = "#1f5fbf", "#555555"


def fullbody_map_figure(summary: Dict[str, Any]) -> Figure:
    """Figure of :func:`dcmpc.fullbody.push_map.fullbody_map`'s summary (unfinished points are left out)."""
    cells = summary["cells"]
    dirs = list(dict.fromkeys(c["direction"] for c in cells))
    fig = Figure(figsize=(max(6.5, 4.0 * len(dirs) + 0.5), 4.3))
    FigureCanvasAgg(fig)
    axs = fig.subplots(1, len(dirs), squeeze=False)[0]
    for ax, d in zip(axs, dirs):
        mine = sorted((c for c in cells if c["direction"] == d), key=lambda c: c["time_s"])
        for plant, colour, label, marker in (("lipfm", LIPFM, "LIPFM (same robot parameters)", "s"),
                                             ("fullbody", FULLBODY, f"full body ({summary['robot']})", "o")):
            pts = [(c["time_s"], c[plant]["max_force_N"]) for c in mine if c[plant] is not None]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=marker, color=colour, label=label,
                        linestyle="--" if plant == "lipfm" else "-")
            capped = [(c["time_s"], c[plant]["max_force_N"]) for c in mine if c[plant] is not None and c[plant]["capped"]]
            if capped:  # the cap was recovered: the true maximum is higher
                ax.plot([p[0] for p in capped], [p[1] for p in capped], marker="^", color=colour, linestyle="none",
                        markersize=10, fillstyle="none", label=f"{plant}: cap recovered (max is higher)")
        for c in mine:
            if c["ratio"] is not None:
                ax.annotate(f"{100 * c['ratio']:.0f} %", (c["time_s"], c["fullbody"]["max_force_N"]),
                            textcoords="offset points", xytext=(0, -14), ha="center", fontsize=8, color=FULLBODY)
        ax.set_title(f"push {d}")
        ax.set_xlabel(f"push time in step {summary['step']} [s]")
        ax.set_ylabel("max recovered push [N]")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axs[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"Max push, {summary['robot']}: full body vs LIPFM with the same robot parameters\n"
                 f"({summary['duration_s']:g} s push at step {summary['step']}, {summary['resolution_N']:g} N grid, "
                 f"{summary['steps']}-step walk, {summary['controller']})", fontsize=10)
    fig.tight_layout()
    return fig
