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


def _positive(x: np.ndarray) -> np.ndarray:
    """x with its values <= 0 masked (NaN): a log axis cannot draw them, and a floor would
    draw a zero as a line decades below the data."""
    x = np.asarray(x, dtype=float)
    return np.where(x > 0, x, np.nan)


def residual_lines(ax: Axes, series: Mapping[str, np.ndarray]) -> list[Line2D]:
    """||e_x||, the detection threshold and the dead-zone threshold of a run's or a
    diagnosis's series, on a log scale whose lower end is a decade below the residual's
    1st percentile. A dead zone of zero is not drawn; its legend entry says so."""
    t = series["t"]
    r = _positive(series["residual"])
    lines = ax.semilogy(t, r, color="C0", lw=1, label="||e_x||")
    lines += ax.semilogy(
        t, _positive(series["threshold"]), color="C1", lw=1.2, label="detection threshold"
    )
    dz = _positive(series["dead_zone"])
    if np.isfinite(dz).any():
        lines += ax.semilogy(t, dz, "g:", lw=1, label="dead-zone threshold ε(t)")
    else:
        lines += ax.plot([], [], "g:", lw=1, label="dead-zone threshold ε(t) = 0")
    finite = r[np.isfinite(r)]
    if finite.size:
        low = 10.0 ** np.floor(np.log10(np.percentile(finite, 1.0)) - 1.0)
        ax.set_ylim(bottom=low)
    return lines
