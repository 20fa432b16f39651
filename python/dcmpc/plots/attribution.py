"""Strategy attribution: a stacked bar of the strategies' shares per push timing, one panel per direction.

Input records::

    {"direction": "+x", "time_s": 0.1, "attribution": attribute(result)}   # or "shares": {...}

(optionally ``"controller"``: one figure row per controller). Shares are the signed fractions of
:func:`dcmpc.experiments.attribution.attribute` (they sum to 1 with the residual and the pattern
term): positive parts are stacked upward from 0, negative parts (a strategy working against the
correction in the window) downward, so every bar spans exactly what was attributed. A bar whose
walk fell is marked with a red ✕ above it.
"""
from __future__ import annotations

from typing import Any, Dict, Mapping, Optional, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from . import style
from .robustness_map import DIRECTIONS

#: the attribution terms in report order (those of dcmpc.experiments.attribution; test_figures checks)
TERMS = tuple(style.STRATEGY_LABELS)


def _shares(record: Mapping[str, Any]) -> Optional[Dict[str, float]]:
    shares = record.get("shares")
    if shares is None and record.get("attribution") is not None:
        shares = record["attribution"].get("shares")
    if shares is None or any(shares.get(k) is None for k in TERMS):
        return None
    return {k: float(shares[k]) for k in TERMS}


def _recovered(record: Mapping[str, Any]) -> bool:
    a = record.get("attribution") or {}
    return bool(record.get("recovered", a.get("recovered", True)))


def attribution_figure(records: Sequence[Mapping[str, Any]], *, title: Optional[str] = None) -> Figure:
    """Build the stacked-bar figure (a Figure with an Agg canvas)."""
    for i, r in enumerate(records):
        if "direction" not in r or "time_s" not in r:
            raise ValueError(f"records[{i}]: needs direction and time_s")
    controllers = list(dict.fromkeys(r.get("controller", "") for r in records)) or [""]
    directions = [(d, name) for d, name in DIRECTIONS if any(r["direction"] == d for r in records)] or [DIRECTIONS[0]]
    fig = Figure(figsize=(4.6 * len(directions) + 1.0, 3.6 * len(controllers) + 1.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(controllers), len(directions), sharey=True, squeeze=False))
    for row, c in enumerate(controllers):
        for col, (d, name) in enumerate(directions):
            ax = axes[row, col]
            mine = sorted((r for r in records if r.get("controller", "") == c and r["direction"] == d),
                          key=lambda r: float(r["time_s"]))
            times = [float(r["time_s"]) for r in mine]
            width = 0.7 * (min(np.diff(times)) if len(times) > 1 else 0.1)
            for r, t in zip(mine, times):
                shares = _shares(r)
                if shares is None:
                    ax.text(t, 0.5, "n/a", ha="center", va="center", fontsize=8, color=style.MUTED, rotation=90)
                    continue
                up = down = 0.0
                for k in TERMS:
                    v = shares[k]
                    bottom = up if v >= 0 else down
                    ax.bar(t, v, width, bottom=bottom, color=style.STRATEGY_COLOURS[k], ec="white", lw=0.4, zorder=3)
                    if v >= 0:
                        up += v
                    else:
                        down += v
                if not _recovered(r):
                    ax.plot(t, max(up, 1.0) + 0.05, marker="x", color=style.PUSH, ms=8, mew=2, zorder=4)
            ax.axhline(0.0, color=style.SIGNAL, lw=0.8, zorder=4)
            ax.axhline(1.0, color=style.MUTED, lw=0.6, ls=":", zorder=2)
            ax.grid(True, axis="y", color="0.9", lw=0.6, zorder=0)
            ax.set_title(name + (f" — {c}" if c else ""), fontsize=11, fontweight="bold")
            ax.set_xlabel("push start [s into the 2nd step]", fontsize=9.5)
            if times:
                ax.set_xticks(times)
                ax.set_xticklabels([f"{t:g}" for t in times], fontsize=8.5)
            else:
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", color=style.MUTED)
            ax.tick_params(labelsize=8.5)
        axes[row, 0].set_ylabel("share of the correction [–]", fontsize=9.5)
    handles = [Patch(color=style.STRATEGY_COLOURS[k], label=style.STRATEGY_LABELS[k]) for k in TERMS]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=9, frameon=False)
    fig.suptitle(title or "Strategy attribution: share of the push's DCM error corrected by each strategy",
                 fontsize=12.5, fontweight="bold")
    return fig
