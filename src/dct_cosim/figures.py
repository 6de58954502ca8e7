"""Figures as PNG bytes: matplotlib on its Agg backend, imported on first use (a run that
writes no plot never imports it), with the margins every plot of the project shares."""

from __future__ import annotations

import io
from typing import Any


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# Fixed margins rather than tight_layout, which draws the whole figure once more to measure it
# (two thirds of the time of a plot)
MARGINS = {"left": 0.1, "right": 0.97, "top": 0.96, "bottom": 0.05, "hspace": 0.1}


def figure_png(figure: Any, dpi: int = 100) -> bytes:
    """A matplotlib figure as PNG bytes (for write_atomic); the figure is closed."""
    plt = pyplot()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    plt.close(figure)
    return buffer.getvalue()
