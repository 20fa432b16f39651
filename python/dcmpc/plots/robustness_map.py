"""Fig. 4: the largest recoverable push versus push timing, per direction, with the theoretical ceiling.

Input records (one per grid point, as the sweep writes them)::

    {"controller": "nmpc", "direction": "+x", "time_s": 0.1, "max_force_N": 470.0,
     "nominal_impulse_Ns": 23.5, "capped": False}

``direction`` is ``"+x"`` (forward), ``"+y"`` (left) or ``"-y"`` (right); ``time_s`` the push start in
s since the 2nd step began. The ceiling uses the same form with ``controller = "ceiling"``. Panels:
forward, +y, -y; y axis the nominal impulse F x duration [N s] with the force [N] on the right (force = nominal impulse / push
duration). Controllers are lines with markers (a capped point, where the search hit its cap and the
true maximum is higher, is drawn hollow with an upward arrow); the ceiling is a dark dashed line
with a hatched band between the best controller and it (the margin no controller reached), and
every controller's mean fraction of the ceiling (over the timings every controller of the panel
and the ceiling have, so that the shares compare the same pushes) is written below the panel.
Every controller has its own marker shape; a curve that coincides with an earlier one at a timing
is shifted slightly to the right there, so that no marker hides another. A controller point above the ceiling (which must not happen) is circled in red and
named in the panel. Paper reference points (``{"direction", "time_s", "nominal_impulse_Ns", "label"}``) are drawn as
large open crosses behind the curves (their labels go to the legend).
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
_REQUIRED = ("controller", "direction", "time_s", "nominal_impulse_Ns")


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
    pts = sorted((float(r["time_s"]), float(r["nominal_impulse_Ns"]), bool(r.get("capped", False))) for r in records
                 if r["controller"] == controller and r["direction"] == direction)
    if not pts:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)
    t, i, c = zip(*pts)
    return np.array(t), np.array(i), np.array(c, dtype=bool)


def common_timings(records: Sequence[Mapping[str, Any]], ceiling: Sequence[Mapping[str, Any]],
                   direction: str) -> List[float]:
    """The push timings at which every controller and the ceiling have a point in ``direction``."""
    sets = [{round(float(r["time_s"]), 9) for r in group if r["direction"] == direction and r["controller"] == name}
            for group, names in ((records, dict.fromkeys(r["controller"] for r in records)), (ceiling, [CEILING]))
            for name in names]
    sets = [x for x in sets if x]
    return sorted(set.intersection(*sets)) if sets else []


def ceiling_fractions(records: Sequence[Mapping[str, Any]], ceiling: Sequence[Mapping[str, Any]]
                      ) -> Dict[str, Dict[str, Optional[float]]]:
    """controller -> direction -> mean of nominal impulse / the ceiling's over the timings that every
    controller of the direction and the ceiling have (so the shares compare the same pushes; None
    when there is no such timing or the ceiling is 0 there)."""
    records = _check(records, "records")
    ceiling = _check(ceiling, "ceiling")
    out: Dict[str, Dict[str, Optional[float]]] = {}
    common = {d: set(common_timings(records, ceiling, d)) for d, _ in DIRECTIONS}
    for name in dict.fromkeys(r["controller"] for r in records):
        out[name] = {}
        for d, _ in DIRECTIONS:
            t, i, _c = _series(records, name, d)
            tc, ic, _cc = _series(ceiling, CEILING, d)
            ref = {round(a, 9): b for a, b in zip(tc, ic)}
            ratios = [v / ref[round(a, 9)] for a, v in zip(t, i)
                      if round(a, 9) in common[d] and ref.get(round(a, 9), 0.0) > 0]
            out[name][d] = float(np.mean(ratios)) if ratios else None
    return out


#: one marker shape per controller (in order), so that coinciding curves stay distinguishable
_MARKERS = ("o", "s", "D", "v", "^", "P", "X", "<", ">", "h")


def _dodges(series: Dict[str, tuple], step: float) -> Dict[str, float]:
    """A small horizontal offset per controller for curves that coincide with an earlier one at a
    timing (same value within 1 %), so that no marker hides another; 0 for the rest."""
    out, seen = {}, []
    for name, (t, i, _c) in series.items():
        shared = sum(1 for other in seen if any(abs(a - b) < 1e-9 and abs(v - w) <= 0.01 * max(abs(w), 1e-9)
                                                for a, v in zip(t, i) for b, w in zip(*other[:2])))
        out[name] = step * shared
        seen.append((t, i))
    return out


def robustness_map_figure(records: Sequence[Mapping[str, Any]], ceiling: Optional[Sequence[Mapping[str, Any]]] = None,
                          *, duration_s: float = 0.05, paper: Optional[Sequence[Mapping[str, Any]]] = None,
                          title: Optional[str] = None) -> Figure:
    """Build the Fig.-4 map (a Figure with an Agg canvas). ``duration_s`` [s] converts the nominal impulse to force
    for the right axis (the push duration of the sweep)."""
    if not duration_s > 0:
        raise ValueError(f"duration_s: must be > 0 s, got {duration_s!r}")
    records = _check(records, "records")
    ceiling = _check(ceiling or [], "ceiling")
    paper = list(paper or [])
    controllers = list(dict.fromkeys(r["controller"] for r in records))
    colours = style.controller_colours(controllers)
    markers = {c: _MARKERS[k % len(_MARKERS)] for k, c in enumerate(controllers)}
    fractions = ceiling_fractions(records, ceiling) if ceiling else {}

    fig = Figure(figsize=(15.0, 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(2, 3, sharex="col", gridspec_kw={"height_ratios": [5.0, 1.15]})
    axes, notes = grid[0], grid[1]
    for ax in axes[1:]:
        ax.sharey(axes[0])
    top = max([float(r["nominal_impulse_Ns"]) for r in records + ceiling + paper] or [1.0])
    all_t = sorted({float(r["time_s"]) for r in records + ceiling} or {0.0})
    step = 0.012 * max(all_t[-1] - all_t[0], 0.1)
    for ax, note, (d, name) in zip(axes, notes, DIRECTIONS):
        best_t: Dict[float, float] = {}
        series = {c: _series(records, c, d) for c in controllers}
        series = {c: v for c, v in series.items() if len(v[0])}
        dodge = _dodges(series, step)
        for c, (t, i, capped) in series.items():
            tt = t + dodge[c]
            hollow = " no " in c  # the ablation curves: hollow markers, thinner dashed lines
            ax.plot(tt, i, color=colours[c], lw=1.3 if hollow else 1.8, ls="--" if hollow else "-", marker=markers[c],
                    ms=5.5, mfc="white" if hollow else colours[c], mec=colours[c], zorder=4, label=c)
            if capped.any():
                ax.plot(tt[capped], i[capped], ls="none", marker="^", ms=10, mfc="none", mec=colours[c], zorder=5)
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
        for p in paper:  # a large open cross behind the curves: a marker at the same value stays visible
            if p.get("direction") == d:
                ax.plot(float(p["time_s"]), float(p["nominal_impulse_Ns"]), marker="x", color="black", ms=13, mew=1.6,
                        zorder=2)
        ax.set_title(name, fontsize=11.5, fontweight="bold")
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_ylim(0.0, 1.08 * top)
        sec = ax.secondary_yaxis("right", functions=(lambda i: i / duration_s, lambda f: f * duration_s))
        sec.set_ylabel(f"force [N] ({1000 * duration_s:g} ms push)", fontsize=9)
        sec.tick_params(labelsize=8.5)
        ax.tick_params(labelsize=8.5, labelbottom=True)
        ax.set_xlabel("push start [s into the 2nd step]", fontsize=10)
        # the shares of the ceiling, below the panel (never over the curves)
        note.axis("off")
        lines = [f"{c}: {100 * fractions[c][d]:.0f} %" for c in controllers if fractions.get(c, {}).get(d) is not None]
        if lines:
            common = common_timings(records, ceiling, d)
            head = "share of the ceiling (mean over t = " + ", ".join(f"{a:g}" for a in common) + " s)"
            cols = 3
            rows = [lines[k:k + cols] for k in range(0, len(lines), cols)]
            note.text(0.0, 1.0, head + "\n" + "\n".join("    ".join(r) for r in rows), transform=note.transAxes,
                      ha="left", va="top", fontsize=8.5)
    axes[0].set_ylabel("max. recoverable nominal impulse F·Δt [N·s]", fontsize=10)

    handles = [Line2D([], [], color=colours[c], marker=markers[c], lw=1.3 if " no " in c else 1.8,
                      ls="--" if " no " in c else "-", mfc="white" if " no " in c else colours[c], label=c)
               for c in controllers]
    if ceiling:
        handles += [Line2D([], [], color=style.CEILING, ls="--", marker="s", ms=4, lw=2.0, label="theoretical ceiling"),
                    Patch(fc=style.CEILING_BAND, alpha=0.35, hatch="///", ec=style.CEILING, lw=0,
                          label="margin no controller reached")]
    if any(r.get("capped") for r in records):
        handles.append(Line2D([], [], ls="none", marker="^", mfc="none", mec="0.3", ms=9,
                              label="search cap reached (true max higher)"))
    if paper:
        labels = sorted({str(p["label"]) for p in paper if p.get("label")})
        handles.append(Line2D([], [], ls="none", marker="x", color="black", ms=10, mew=1.6,
                              label="paper's stated push" + (f" ({', '.join(labels)})" if labels else "")))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 5), fontsize=9, frameon=False)
    fig.suptitle(title or "Largest recoverable push versus push timing (Fig. 4)" +
                 ("" if ceiling else " — no ceiling given"), fontsize=13, fontweight="bold")
    return fig
