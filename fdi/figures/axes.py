"""What every figure of fdi shares: a new axes of the default size, the residual against its
thresholds (runs and diagnoses draw it the same way), and a PNG written atomically."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: fdi never opens a window

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..io.atomic import atomic_write

__all__ = ["axes_or_new", "residual_lines", "save_png"]


def axes_or_new(ax: Axes | None) -> Axes:
    """``ax``, or the axes of a new figure of fdi's default size."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 3.6))
    return ax


def save_png(fig: Figure, path: Path) -> Path:
    """Lay ``fig`` out, write it to ``path`` as a PNG atomically, and close it."""
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path


def residual_lines(ax: Axes, series: Mapping[str, np.ndarray]) -> list[Line2D]:
    """||e_x||, the detection threshold and the dead-zone threshold of a run's or a
    diagnosis's series, on a log scale."""
    t = series["t"]
    lines = ax.semilogy(t, np.maximum(series["residual"], 1e-9), lw=1, label="||e_x||")
    lines += ax.semilogy(
        t, np.maximum(series["threshold"], 1e-9), "r--", lw=1, label="detection threshold"
    )
    lines += ax.semilogy(
        t, np.maximum(series["dead_zone"], 1e-9), "g:", lw=1, label="dead-zone threshold ε(t)"
    )
    return lines
