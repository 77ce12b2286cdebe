"""A campaign's figures. Each plot function takes ``ax=None`` (a new figure is made) and
returns the artists it drew; ``campaign_figures`` writes them all from the tables' rows."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: fdi never opens a window

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm
from matplotlib.ticker import FuncFormatter, MaxNLocator

from ..figures.axes import axes_or_new, save_png
from .report import wilson
from .spec import FAULTY, CampaignSpec

__all__ = [
    "campaign_figures",
    "plot_benefit_vs_size",
    "plot_detectability_map",
    "plot_histogram",
    "plot_rate_vs_size",
]


def plot_histogram(
    values: Sequence[float],
    label: str,
    ax: Axes | None = None,
    bins: int = 40,
    unit: str = "",
    floor: float | None = None,
) -> Any:
    """A histogram of the finite values, with their median marked (in ``unit``).

    floor: bin logarithmically from this value up, on a log axis, with every value below
    it counted in the first bin; for quantities (delays) that span decades."""
    ax = axes_or_new(ax)
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    edges: Any = bins
    if floor is not None and x.size:
        top = max(float(np.max(x)), 2.0 * floor)
        edges = np.geomspace(floor, top * 1.0001, bins + 1)
        ax.set_xscale("log")
    out = ax.hist(np.maximum(x, floor) if floor is not None else x, bins=edges, alpha=0.8)
    if x.size:
        med = float(np.median(x))
        text = f"median {med:.3g} {unit}".rstrip()
        ax.axvline(max(med, floor or med), color="k", ls="--", lw=1, label=text)
        ax.legend(fontsize=8)
    ax.set_xlabel(label)
    ax.set_ylabel("runs")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # a count: no tick at half a run
    ax.grid(True, alpha=0.3)
    return out


def _bins(sizes: np.ndarray, count: int) -> np.ndarray:
    lo, hi = float(np.min(sizes)), float(np.max(sizes))
    return np.linspace(lo, hi if hi > lo else lo + 1.0, count + 1)


def plot_rate_vs_size(
    sizes: Sequence[float],
    events: Sequence[bool],
    label: str,
    ax: Axes | None = None,
    bins: int = 8,
    **style: Any,
) -> Any:
    """The rate of ``events`` per bin of fault size [N], with 95 % Wilson intervals."""
    ax = axes_or_new(ax)
    s, e = np.asarray(sizes, dtype=float), np.asarray(events, dtype=bool)
    if s.size == 0:
        return None
    edges = _bins(s, bins)
    which = np.clip(np.digitize(s, edges) - 1, 0, bins - 1)
    mid, val, err = [], [], []
    for b in range(bins):
        n = int(np.sum(which == b))
        if n:
            k = int(np.sum(e[which == b]))
            lo, hi = wilson(k, n)
            mid.append(0.5 * (edges[b] + edges[b + 1]))
            val.append(k / n)
            err.append((k / n - lo, hi - k / n))
    out = ax.errorbar(mid, val, yerr=np.array(err).T, fmt="o-", capsize=3, label=label, **style)
    ax.set_xlabel("fault size ‖Δf‖ [N]")
    ax.set_ylabel("rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return out


def plot_benefit_vs_size(
    sizes: Sequence[float], benefit: Sequence[float], ax: Axes | None = None, bins: int = 8
) -> Any:
    """Accommodation benefit (rms error without over with) per run against fault size, and
    its median per bin; 1 (no benefit) is marked."""
    ax = axes_or_new(ax)
    s, b = np.asarray(sizes, dtype=float), np.asarray(benefit, dtype=float)
    out: list[Any] = [ax.scatter(s, b, s=6, alpha=0.4, color="tab:blue", label="runs")]
    if s.size:
        edges = _bins(s, bins)
        which = np.clip(np.digitize(s, edges) - 1, 0, bins - 1)
        pts = [
            (0.5 * (edges[k] + edges[k + 1]), np.median(b[which == k]))
            for k in range(bins)
            if np.any(which == k)
        ]
        out += ax.plot(*zip(*pts, strict=True), "k-o", ms=3, label="median per bin")
    out.append(ax.axhline(1.0, color="tab:red", ls=":", lw=1, label="no benefit"))
    ax.set_yscale("log")
    ax.set_xlabel("fault size ‖Δf‖ [N]")
    ax.set_ylabel("rms error: fault / accommodated")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return out


def plot_detectability_map(
    q1: Sequence[float],
    q2: Sequence[float],
    bias: Sequence[float],
    ax: Axes | None = None,
    title: str = "",
    vmin: float | None = None,
    vmax: float | None = None,
) -> Any:
    """The minimum detectable bias [N] over the posture plane (q1, q2) [rad], on a log
    colour scale with each cell's value written in it (grids up to 12 x 12); postures
    where no bias up to the search's maximum is detected are grey, marked "none"."""
    ax = axes_or_new(ax)
    a1, a2 = np.unique(np.asarray(q1, float)), np.unique(np.asarray(q2, float))
    grid = np.full((a2.size, a1.size), np.nan)
    for x, y, v in zip(q1, q2, bias, strict=True):
        grid[np.searchsorted(a2, y), np.searchsorted(a1, x)] = v
    finite = np.isfinite(grid) & (grid > 0)
    shown = np.ma.masked_invalid(np.where(finite, grid, np.nan))
    ax.set_facecolor("0.8")
    lo = vmin if vmin is not None else (float(np.min(grid[finite])) if finite.any() else 1.0)
    hi = vmax if vmax is not None else (float(np.max(grid[finite])) if finite.any() else 10.0)
    vlo, vhi = min(lo, hi / 10.0), max(hi, lo * 1.01)
    norm = LogNorm(vmin=vlo, vmax=vhi)
    mesh = ax.pcolormesh(_edges(a1), _edges(a2), shown, cmap="viridis", norm=norm)
    bar = ax.figure.colorbar(mesh, ax=ax, label="minimum detectable bias [N]")
    bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))  # 10, not 10^1
    bar.ax.yaxis.set_minor_formatter(FuncFormatter(_two_five))
    if a1.size <= 12 and a2.size <= 12:
        for i, y in enumerate(a2):
            for j, x in enumerate(a1):
                v = grid[i, j]
                if np.isnan(v):
                    continue
                dark = bool(finite[i, j]) and v < math.sqrt(vlo * vhi)
                text = f"{v:.0f}" if finite[i, j] else "none"
                ax.text(
                    x, y, text, ha="center", va="center", fontsize=6, color="w" if dark else "k"
                )
    ax.set_xlabel("q1 [rad]")
    ax.set_ylabel("q2 [rad]")
    ax.set_title(title, fontsize=9)
    return mesh


def _two_five(v: float, _: Any) -> str:
    """A minor tick's label on a log scale: only at 2 and 5 times a power of ten."""
    lead = v / 10.0 ** math.floor(math.log10(v)) if v > 0 else 0.0
    return f"{v:g}" if round(lead) in (2, 5) and abs(lead - round(lead)) < 1e-6 else ""


def _edges(a: np.ndarray) -> np.ndarray:
    """Cell edges: halfway between samples, and the outer ones at the first and last
    sample, so that the map ends where the sampled grid ends (the edge cells are half
    cells); a single sample gets a cell of 1 about it."""
    if a.size == 1:
        return np.array([a[0] - 0.5, a[0] + 0.5])
    mid = 0.5 * (a[1:] + a[:-1])
    return np.concatenate([[a[0]], mid, [a[-1]]])


def campaign_figures(
    rows: list[dict[str, Any]],
    detect: list[dict[str, Any]] | None,
    spec: CampaignSpec,
    out: Path,
) -> list[Path]:
    """Write the campaign's figures into ``out``; returns the paths written."""
    ok = [r for r in rows if r["error"] is None]
    faulty = [r for r in ok if r["scenario"] in FAULTY]
    detected = [r for r in faulty if r["detected"]]
    written = []
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    plot_histogram(
        [1e3 * r["detection_delay"] for r in detected],
        "detection delay [ms] (log bins; a delay under 1 ms in the first)",
        ax,
        unit="ms",
        floor=1.0,
    )
    ax.set_title(f"{spec.name}: detection delay ({len(detected)} detected runs)", fontsize=9)
    written.append(save_png(fig, out / "detection_delay.png"))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    plot_histogram(
        [r["identification_error_final"] for r in detected],
        "‖w − Δf‖ at the end [N]",
        ax,
        unit="N",
    )
    ax.set_title(f"{spec.name}: identification error", fontsize=9)
    written.append(save_png(fig, out / "identification_error.png"))
    sized = [r for r in ok if r["fault_size"] is not None]
    if sized:
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        healthy = [r for r in sized if r["scenario"] == "healthy"]
        armed = [r for r in sized if r["scenario"] in FAULTY and r["false_alarms"] == 0]
        plot_rate_vs_size(
            [r["fault_size"] for r in healthy],
            [r["false_alarms"] > 0 for r in healthy],
            "false alarms (healthy runs)",
            ax,
            color="tab:orange",
        )
        plot_rate_vs_size(
            [r["fault_size"] for r in armed],
            [not r["detected"] for r in armed],
            "missed detections",
            ax,
            color="tab:blue",
        )
        ax.set_title(f"{spec.name}: rates against fault size (95 % intervals)", fontsize=9)
        written.append(save_png(fig, out / "rates_vs_fault_size.png"))
        acc = [r for r in sized if r["accommodation_benefit"] is not None]
        if acc:
            fig, ax = plt.subplots(figsize=(6.4, 3.6))
            plot_benefit_vs_size(
                [r["fault_size"] for r in acc], [r["accommodation_benefit"] for r in acc], ax
            )
            ax.set_title(f"{spec.name}: accommodation benefit", fontsize=9)
            written.append(save_png(fig, out / "benefit_vs_fault_size.png"))
    if detect and spec.detectability is not None:
        dirs = spec.detectability.directions
        finite = [
            r["minimum_detectable_bias"]
            for r in detect
            if r["error"] is None and math.isfinite(r["minimum_detectable_bias"])
        ]
        vmin, vmax = (min(finite), max(finite)) if finite else (None, None)
        cols = min(len(dirs), 2)
        rows_n = -(-len(dirs) // cols)
        fig, axs = plt.subplots(rows_n, cols, figsize=(5.2 * cols, 3.8 * rows_n), squeeze=False)
        for k, d in enumerate(dirs):
            mine = [r for r in detect if r["direction"] == k and r["error"] is None]
            plot_detectability_map(
                [r["q1"] for r in mine],
                [r["q2"] for r in mine],
                [r["minimum_detectable_bias"] for r in mine],
                axs[k // cols, k % cols],
                title=f"bias along {np.round(d, 2).tolist()}",
                vmin=vmin,
                vmax=vmax,
            )
        for k in range(len(dirs), rows_n * cols):
            axs[k // cols, k % cols].set_visible(False)
        written.append(save_png(fig, out / "detectability_map.png"))
    return written
