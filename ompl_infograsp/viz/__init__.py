"""Views of a run's result dict: the Fig. 1-style PNG and the interactive offline HTML.

``render_figure(result, path)`` (matplotlib, Agg) and ``render_html(result, path)`` (plotly, with
plotly.js inlined so the file opens offline) take the dict written as a run's ``result.json``.
"""

from __future__ import annotations

from .figure import read_view_data, render_figure
from .html import render_html

__all__ = ["read_view_data", "render_figure", "render_html"]
