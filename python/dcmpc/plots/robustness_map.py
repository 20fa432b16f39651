"""Fig. 4: the largest recoverable push versus push timing, per direction, with the theoretical ceiling.

Input records (one per grid point, as the sweep writes them)::

    {"controller": "nmpc", "direction": "+x", "time_s": 0.1, "max_force_N": 470.0,
     "impulse_Ns": 23.5, "capped": False}

``direction`` is ``"+x"`` (forward), ``"+y"`` (left) or ``"-y"`` (right); ``time_s`` the push start in
s since the 2nd step began. The ceiling uses the same form with ``controller = "ceiling"``. Panels:
forward, +y, -y; y axis the impulse [N s] with the force [N] on the right (force = impulse / push
duration). Controllers are lines with markers (a capped point, where the search hit its cap and the
true maximum is higher, is drawn hollow with an upward arrow); the ceiling is a dark dashed line
with a hatched band between the best controller and it (the margin no controller reached), and
every controller's mean fraction of the ceiling (over the timings where both exist) is written in
the panel. A controller point above the ceiling (which must not happen) is circled in red and
named in the panel. Paper reference points (``{"direction", "time_s", "impulse_Ns", "label"}``) are drawn as
black crosses.
"""
from __future__ import annotations

from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import style

DIRECTIONS = (("+x", "forward push (+x)"), ("+y", "side push, left (+y)"), ("-y", "side push, right (−y)"))
CEILING = "ceiling"
_REQUIRED = ("controller", "direction", "time_s", "impulse_Ns")


def _check(records: Iterable[Mapping[str, Any]], what: str) -> List[Mapping[str, Any]]:
    out = []
    for i, r in enumerate(records or []):
        missing = [k for k in _REQUIRED if k not in r]
        if missing:
            raise ValueError(f"{what}[{i}]: missing {', '.join(missing)} (needs {', '.join(_REQUIRED)})")
        if r["direction"] not in {d for d, _ in DIRECTIONS}:
            raise ValueError(f"{what}[{i}].direction: must be one of +x, +y, -y, got {r['direction']!r}")
        out.append(r)
    return out


def _series(records: Sequence[Mapping[str, Any]], controller: str, direction: str):
    pts = sorted((float(r["time_s"]), float(r["impulse_Ns"]), bool(r.get("capped", False))) for r in records
                 if r["controller"] == controller and r["direction"] == direction)
    if not pts:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)
    t, i, c = zip(*pts)
    return np.array(t), np.array(i), np.array(c, dtype=bool)


def ceiling_fractions(records: Sequence[Mapping[str, Any]], ceiling: Sequence[Mapping[str, Any]]
                      ) -> Dict[str, Dict[str, Optional[float]]]:
    """controller -> direction -> mean of impulse / ceiling impulse over the timings both have
    (None when there is no common timing or the ceiling is 0 there)."""
    records = _check(records, "records")
    ceiling = _check(ceiling, "ceiling")
    out: Dict[str, Dict[str, Optional[float]]] = {}
    for name in dict.fromkeys(r["controller"] for r in records):
        out[name] = {}
        for d, _ in DIRECTIONS:
            t, i, _c = _series(records, name, d)
            tc, ic, _cc = _series(ceiling, CEILING, d)
            ref = {round(a, 9): b for a, b in zip(tc, ic)}
            ratios = [v / ref[round(a, 9)] for a, v in zip(t, i) if round(a, 9) in ref and ref[round(a, 9)] > 0]
            out[name][d] = float(np.mean(ratios)) if ratios else None
    return out


def robustness_map_figure(records: Sequence[Mapping[str, Any]], ceiling: Optional[Sequence[Mapping[str, Any]]] = None,
                          *, duration_s: float = 0.05, paper: Optional[Sequence[Mapping[str, Any]]] = None,
                          title: Optional[str] = None) -> Figure:
    """Build the Fig.-4 map (a Figure with an Agg canvas). ``duration_s`` [s] converts impulse to force
    for the right axis (the push duration of the sweep)."""
    if not duration_s > 0:
        raise ValueError(f"duration_s: must be > 0 s, got {duration_s!r}")
    records = _check(records, "records")
    ceiling = _check(ceiling or [], "ceiling")
    paper = list(paper or [])
    controllers = list(dict.fromkeys(r["controller"] for r in records))
    colours = style.controller_colours(controllers)
    fractions = ceiling_fractions(records, ceiling) if ceiling else {}

    fig = Figure(figsize=(15.0, 5.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3, sharey=True)
    for ax, (d, name) in zip(axes, DIRECTIONS):
        best_t: Dict[float, float] = {}
        for c in controllers:
            t, i, capped = _series(records, c, d)
            if not len(t):
                continue
            ax.plot(t, i, color=colours[c], lw=1.8, marker="o", ms=5, zorder=4, label=c)
            if capped.any():
                ax.plot(t[capped], i[capped], ls="none", marker="^", ms=9, mfc="white", mec=colours[c], zorder=5)
            for a, b in zip(t, i):
                best_t[round(a, 9)] = max(best_t.get(round(a, 9), 0.0), b)
        tc, ic, _cap = _series(ceiling, CEILING, d)
        if len(tc):
            best = np.array([best_t.get(round(a, 9), np.nan) for a in tc])
            ok = np.isfinite(best)
            if ok.any():
                ax.fill_between(tc[ok], best[ok], ic[ok], where=ic[ok] >= best[ok], color=style.CEILING_BAND,
                                alpha=0.35, hatch="///", ec=style.CEILING, lw=0, zorder=1, interpolate=True)
            ax.plot(tc, ic, color=style.CEILING, lw=2.0, ls="--", marker="s", ms=4, zorder=3)
            above = ok & (best > ic * (1 + 1e-9) + 1e-12)
            if above.any():  # a controller above the ceiling: the ceiling (or the map) is wrong; say so loudly
                ax.plot(tc[above], best[above], ls="none", marker="o", ms=14, mfc="none", mec=style.PUSH, mew=2,
                        zorder=6)
                ax.text(0.02, 0.97, "above the ceiling at " + ", ".join(f"{a:g} s" for a in tc[above]),
                        transform=ax.transAxes, ha="left", va="top", color=style.PUSH, fontsize=8.5,
                        fontweight="bold", zorder=7)
        for p in paper:
            if p.get("direction") == d:
                ax.plot(float(p["time_s"]), float(p["impulse_Ns"]), marker="X", color="black", ms=10, mew=0.5,
                        mec="white", zorder=6)
                if p.get("label"):
                    ax.annotate(str(p["label"]), (float(p["time_s"]), float(p["impulse_Ns"])), xytext=(6, 6),
                                textcoords="offset points", fontsize=8)
        lines = [f"{c}: {100 * fractions[c][d]:.0f} % of ceiling" for c in controllers
                 if fractions.get(c, {}).get(d) is not None]
        if lines:
            ax.text(0.98, 0.97, "\n".join(lines), transform=ax.transAxes, ha="right", va="top", fontsize=8.5,
                    bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="0.8", alpha=0.9), zorder=7)
        ax.set_title(name, fontsize=11.5, fontweight="bold")
        ax.set_xlabel("push start [s into the 2nd step]", fontsize=10)
        ax.grid(True, color="0.9", lw=0.6)
        top = max([float(r["impulse_Ns"]) for r in records + ceiling + paper if r.get("direction", "+x")] or [1.0])
        ax.set_ylim(0.0, 1.32 * top)  # room for the fraction box above the curves
        sec = ax.secondary_yaxis("right", functions=(lambda i: i / duration_s, lambda f: f * duration_s))
        sec.set_ylabel(f"force [N] ({1000 * duration_s:g} ms push)", fontsize=9)
        sec.tick_params(labelsize=8.5)
        ax.tick_params(labelsize=8.5)
    axes[0].set_ylabel("max. recoverable impulse [N·s]", fontsize=10)

    handles = [Line2D([], [], color=colours[c], marker="o", lw=1.8, label=c) for c in controllers]
    if ceiling:
        handles += [Line2D([], [], color=style.CEILING, ls="--", marker="s", ms=4, lw=2.0, label="theoretical ceiling"),
                    Patch(fc=style.CEILING_BAND, alpha=0.35, hatch="///", ec=style.CEILING, lw=0,
                          label="margin no controller reached")]
    if any(r.get("capped") for r in records):
        handles.append(Line2D([], [], ls="none", marker="^", mfc="white", mec="0.3", ms=9,
                              label="search cap reached (true max higher)"))
    if paper:
        handles.append(Line2D([], [], ls="none", marker="X", color="black", ms=9, label="paper"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 8), fontsize=9, frameon=False)
    fig.suptitle(title or "Largest recoverable push versus push timing (Fig. 4)" +
                 ("" if ceiling else " — no ceiling given"), fontsize=13, fontweight="bold")
    return fig
