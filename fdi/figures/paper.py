"""Figures of the paper (Figs. 2-5) and of the residual. Each plot function takes ``ax=None``
(a new figure is made) and returns the artists it drew, as python-control does."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: fdi never opens a window

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ..sim.run import RunResult
from .axes import axes_or_new, residual_lines, save_png

__all__ = [
    "FIGURES",
    "impedance_scale",
    "plot_fault_estimates",
    "plot_impedance_error",
    "plot_residual",
    "save_figures",
]

# file name -> (scenario, what it shows): the paper's figure numbers
FIGURES = {
    "fig2_impedance_error_healthy.png": ("healthy", "impedance"),
    "fig3_fault_estimates.png": ("fault", "estimates"),
    "fig4_impedance_error_fault.png": ("fault", "impedance"),
    "fig5_impedance_error_accommodated.png": ("accommodated", "impedance"),
    "residual.png": ("fault", "residual"),
}


def _mark_onset(ax: Axes, result: RunResult) -> list[Line2D]:
    """The fault's onset as a grey dotted line, the detection as a red triangle on the top
    edge with its delay in the legend: a millisecond apart on a 10 s axis, two lines would
    lie on one another."""
    out = []
    onset = result.summary.fault_onset
    if onset is not None:
        out.append(ax.axvline(onset, color="0.4", ls=":", lw=1.2, label="fault onset"))
    det = result.summary.detection_time
    if det is not None:
        delay = "" if onset is None else f" (+{1e3 * (det - onset):.0f} ms)"
        out += ax.plot(
            [det], [1.0], "v", color="tab:red", ms=8, clip_on=False,
            transform=ax.get_xaxis_transform(), label=f"detection{delay}",
        )  # fmt: skip
    return out


def plot_impedance_error(result: RunResult, ax: Axes | None = None) -> list[Line2D]:
    """||xi_true|| = ||p_d - p - p_f(f_true)|| against time (Figs. 2, 4 and 5)."""
    ax = axes_or_new(ax)
    s = result.series
    lines = ax.plot(
        s["t"], 1e3 * np.linalg.norm(s["xi_true"], axis=1), lw=1.2, label=f"{result.name}"
    )
    lines += _mark_onset(ax, result)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("impedance error ||ξ|| [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return lines


def plot_fault_estimates(
    result: RunResult, axes: Sequence[Axes] | None = None, labels: str = "xyz"
) -> list[Line2D]:
    """w_i against the true fault, one axis per task component, detection marked (Fig. 3)."""
    s = result.series
    m = s["w"].shape[1]
    if axes is None:
        _, axs = plt.subplots(m, 1, sharex=True, figsize=(6.4, 2.2 * m), squeeze=False)
        axes = list(axs[:, 0])
    lines: list[Line2D] = []
    for i, ax in enumerate(axes):
        lines += ax.plot(s["t"], s["fault_true"][:, i], "k--", lw=1, label="true fault")
        lines += ax.plot(s["t"], s["w"][:, i], lw=1.2, label="estimate w")
        lines += _mark_onset(ax, result)
        ax.set_ylabel(f"Δf_{labels[i] if i < len(labels) else i} [N]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return lines


def plot_residual(result: RunResult, ax: Axes | None = None) -> list[Line2D]:
    """||e_x|| against the detection threshold and the dead-zone threshold."""
    ax = axes_or_new(ax)
    lines = residual_lines(ax, result.series)
    lines += _mark_onset(ax, result)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("residual [rad, rad/s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return lines


def impedance_scale(results: Mapping[str, RunResult]) -> float:
    """The top of the impedance-error axis [mm] shared by Figs. 2, 4 and 5, so that the
    benefit of accommodation reads from the figures, not from their axes."""
    tops = [
        1e3 * float(np.nanmax(np.linalg.norm(r.series["xi_true"], axis=1)))
        for r in results.values()
    ]
    return 1.05 * max([t for t in tops if np.isfinite(t)], default=1.0)


def save_figures(results: Mapping[str, RunResult], out_dir: Path) -> list[Path]:
    """Write every figure whose scenario is among ``results``; returns the paths written.
    The impedance errors of every scenario share one scale."""
    written = []
    top = impedance_scale(results)
    for name, (scenario, kind) in FIGURES.items():
        if scenario not in results:
            continue
        r = results[scenario]
        if kind == "estimates":
            m = r.series["w"].shape[1]
            fig, axs = plt.subplots(m, 1, sharex=True, figsize=(6.4, 2.2 * m), squeeze=False)
            plot_fault_estimates(r, list(axs[:, 0]))
            axs[0, 0].set_title("Fault estimates (paper Fig. 3)")
        else:
            fig, ax = plt.subplots(figsize=(6.4, 3.6))
            if kind == "impedance":
                plot_impedance_error(r, ax)
                ax.set_ylim(0.0, top)
                ax.set_title(f"Impedance error, {scenario}")
            else:
                plot_residual(r, ax)
                ax.set_title(f"Residual and thresholds, {scenario}")
        written.append(save_png(fig, Path(out_dir) / name))
    return written
