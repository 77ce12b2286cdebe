"""Figures of a diagnosed log: the residual against its thresholds, the fault estimate and
the alarm with the sample flags. Each takes ``ax=None`` and returns what it drew."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ..logs.diagnosis import Diagnosis
from .axes import axes_or_new, residual_lines, save_png

__all__ = ["plot_alarm", "plot_diagnosis_estimate", "plot_diagnosis_residual", "save_diagnosis"]


def _detection(ax: Axes, d: Diagnosis) -> list[Line2D]:
    det = d.summary.get("detection_time")
    return (
        [] if det is None else [ax.axvline(det, color="tab:red", ls="--", lw=1, label="detection")]
    )


def plot_diagnosis_residual(d: Diagnosis, ax: Axes | None = None) -> list[Line2D]:
    """||e_x|| against the detection and dead-zone thresholds (log scale)."""
    ax = axes_or_new(ax)
    lines = residual_lines(ax, d.series)
    lines += _detection(ax, d)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("residual [rad, rad/s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return lines


def plot_diagnosis_estimate(
    d: Diagnosis, axes: Sequence[Axes] | None = None, names: Sequence[str] = ()
) -> list[Line2D]:
    """The fault estimate w, one axis per task component."""
    w = d.series["w"]
    m = w.shape[1]
    if axes is None:
        _, axs = plt.subplots(m, 1, sharex=True, figsize=(6.4, 2.2 * m), squeeze=False)
        axes = list(axs[:, 0])
    lines: list[Line2D] = []
    for i, ax in enumerate(axes):
        lines += ax.plot(d.series["t"], w[:, i], lw=1.2, label="estimate w")
        lines += _detection(ax, d)
        ax.set_ylabel(f"w_{names[i] if i < len(names) else i} [N]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return lines


def plot_alarm(d: Diagnosis, ax: Axes | None = None) -> list[Line2D]:
    """The latched alarm, and the samples that were invalid, followed a gap, or had the
    sensor-health flag down."""
    ax = axes_or_new(ax)
    s = d.series
    lines = ax.step(s["t"], s["alarm"].astype(float), where="post", lw=1.2, label="alarm")
    for k, (name, y) in enumerate((("valid", "invalid sample"), ("gap", "gap"))):
        mask = ~s[name] if name == "valid" else s[name]
        if np.any(mask):
            lines += ax.plot(s["t"][mask], np.full(mask.sum(), 1.1 + 0.1 * k), "|", label=y)
    if np.any(~s["sensor_ok"]):
        lines += ax.step(
            s["t"], 1.0 - s["sensor_ok"].astype(float), where="post", lw=1, label="sensor unhealthy"
        )
    ax.set_ylim(-0.1, 1.4)
    ax.set_xlabel("time [s]")
    ax.set_yticks([0, 1])
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return lines


def save_diagnosis(d: Diagnosis, out_dir: Path, names: Sequence[str] = ()) -> list[Path]:
    """residual.png, estimate.png and alarm.png into ``out_dir``."""
    out = []
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    plot_diagnosis_residual(d, ax)
    ax.set_title("Residual and thresholds")
    out.append(save_png(fig, Path(out_dir) / "residual.png"))
    m = d.series["w"].shape[1]
    fig, axs = plt.subplots(m, 1, sharex=True, figsize=(6.4, 2.2 * m), squeeze=False)
    plot_diagnosis_estimate(d, list(axs[:, 0]), names)
    axs[0, 0].set_title("Fault estimate")
    out.append(save_png(fig, Path(out_dir) / "estimate.png"))
    fig, ax = plt.subplots(figsize=(6.4, 2.6))
    plot_alarm(d, ax)
    ax.set_title("Alarm and sample flags")
    out.append(save_png(fig, Path(out_dir) / "alarm.png"))
    return out
