"""What every PNG figure of the reports shares: a bare matplotlib Figure on the Agg canvas.

No pyplot, no global backend switch, no display: a report can be drawn in a worker or on a
machine without a screen.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

DPI = 120


def new_figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(figure)
    return figure


def save_png(figure: Any, path: Path) -> Path:
    figure.savefig(path, format="png", bbox_inches="tight")
    return path


def message(axes: Any, text: str) -> None:
    """An empty panel that says why it is empty."""
    axes.set_axis_off()
    axes.text(0.5, 0.5, text, ha="center", va="center", transform=axes.transAxes)
