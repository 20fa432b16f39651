"""Figures (matplotlib, drawn on an Agg canvas: no display and no global backend change needed).

One module per figure family:
    response        -- Fig.-3-style response of one walk (time series per axis + top view).
    robustness_map  -- Fig. 4: largest recoverable push vs push timing, with the theoretical ceiling.
    attribution     -- strategy shares per push timing (stacked bars).
    overlay         -- Fig. 5: several walks overlaid.
    experiment      -- Fig. 8: experiment walk with the solve-time trace and histogram.
    animation       -- GIF / MP4 of one walk (top view + stick-figure side view).
    walking         -- top view of a turning walk (rotated soles).

Every ``*_figure`` function returns a :class:`matplotlib.figure.Figure`; :func:`save` writes it
as PNG (or SVG, by the extension) atomically.
"""
from ..atomic import atomic_open
from .attribution import attribution_figure
from .experiment import experiment_figure
from .overlay import overlay_figure
from .response import response_figure
from .robustness_map import robustness_map_figure
from .walking import turning_top_view_figure

__all__ = ["attribution_figure", "experiment_figure", "overlay_figure", "response_figure", "robustness_map_figure",
           "save", "turning_top_view_figure"]


def save(fig, path: str, dpi: int = 110) -> str:
    """Write ``fig`` to ``path`` (format from the extension: .png or .svg); it appears complete or
    not at all. Returns the path."""
    fmt = path.rsplit(".", 1)[-1].lower() if "." in path else ""
    if fmt not in ("png", "svg"):
        raise ValueError(f"path: must end in .png or .svg, got {path!r}")
    with atomic_open(path) as f:
        fig.savefig(f, format=fmt, dpi=dpi)
    return path
