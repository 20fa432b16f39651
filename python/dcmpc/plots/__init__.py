"""Figures (matplotlib, drawn on an Agg canvas: no display and no global backend change needed).

One module per figure family:
    response  -- Fig.-3-style response of one walk (time series per axis + top view).
"""
from .response import response_figure

__all__ = ["response_figure"]
