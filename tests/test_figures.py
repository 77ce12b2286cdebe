"""The paper's figures and the residual figure, read as python-control's tests read theirs:
each plot function returns its artists, and their labels, data and scales are checked."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import fdi
import fdi.figures.paper as paper
from fdi.config.experiment import load_config
from fdi.figures.axes import residual_lines

from .conftest import CONFIGS


@pytest.fixture(scope="module")
def runs():
    cfg = load_config(CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=0.6", "fault.onset=0.3"])
    return {r.name: r for r in fdi.simulate_all(cfg)}


def test_onset_and_detection_are_told_apart(runs):
    fig, ax = plt.subplots()
    lines = paper.plot_impedance_error(runs["fault"], ax)
    by_label = {line.get_label(): line for line in lines}
    delay = 1e3 * (runs["fault"].summary.detection_time - 0.3)
    label = f"detection (+{delay:.0f} ms)"
    assert set(by_label) == {"fault", "fault onset", label}
    onset, det = by_label["fault onset"], by_label[label]
    assert list(onset.get_xdata()) == [0.3, 0.3] and onset.get_linestyle() == ":"
    # a marker on the top edge, not a second vertical line on top of the onset's
    assert det.get_linestyle() == "None" and det.get_marker() == "v"
    assert list(det.get_xdata()) == [runs["fault"].summary.detection_time]
    assert list(det.get_ydata()) == [1.0]
    plt.close(fig)


def test_the_impedance_figures_share_one_scale(runs, tmp_path, monkeypatch):
    tops = {}

    def keep(fig, path):
        tops[path.name] = fig.axes[0].get_ylim()
        plt.close(fig)
        return path

    monkeypatch.setattr(paper, "save_png", keep)
    written = paper.save_figures(runs, tmp_path)
    assert [p.name for p in written] == list(paper.FIGURES)
    impedance = {k: v for k, v in tops.items() if "impedance" in k}
    assert len(impedance) == 3 and len(set(impedance.values())) == 1
    worst = max(1e3 * np.linalg.norm(r.series["xi_true"], axis=1).max() for r in runs.values())
    assert impedance["fig4_impedance_error_fault.png"] == pytest.approx((0.0, 1.05 * worst))


def test_the_residual_figure_masks_zeros_and_starts_a_decade_below(runs):
    s = dict(runs["fault"].series)
    fig, ax = plt.subplots()
    lines = residual_lines(ax, s)
    assert [line.get_label() for line in lines] == [
        "||e_x||", "detection threshold", "dead-zone threshold ε(t)"
    ]  # fmt: skip
    assert lines[0].get_color() != lines[1].get_color() and lines[1].get_linestyle() == "-"
    r = s["residual"][s["residual"] > 0]
    assert ax.get_ylim()[0] == pytest.approx(10.0 ** np.floor(np.log10(np.percentile(r, 1)) - 1))
    assert np.isnan(lines[0].get_ydata()[0])  # the first residual is zero: not drawn at 1e-9
    plt.close(fig)
    # a zero dead zone is said in the legend, not drawn as a line at the axis' floor
    s["dead_zone"] = np.zeros_like(s["dead_zone"])
    fig, ax = plt.subplots()
    lines = residual_lines(ax, s)
    assert lines[2].get_label() == "dead-zone threshold ε(t) = 0"
    assert len(lines[2].get_xdata()) == 0
    plt.close(fig)


def test_the_campaign_histogram_counts_whole_runs():
    from fdi.campaign.figures import plot_histogram

    fig, ax = plt.subplots()
    plot_histogram([0.1, 0.2, 0.2, 0.5], "error [N]", ax, bins=4)
    fig.canvas.draw()
    ticks = ax.get_yticks()
    assert len(ticks) >= 2 and np.allclose(ticks, np.round(ticks))
    plt.close(fig)


def test_the_detectability_map_ends_where_the_grid_ends():
    from fdi.campaign.figures import plot_detectability_map

    q1 = [-1.0, 0.0, 1.0] * 2
    q2 = [0.5] * 3 + [2.5] * 3
    fig, ax = plt.subplots()
    mesh = plot_detectability_map(q1, q2, [4.0, 6.0, 8.0, 5.0, 7.0, 9.0], ax)
    corners = mesh.get_coordinates()  # (rows + 1, cols + 1, 2) cell corners
    assert corners[..., 0].min() == -1.0 and corners[..., 0].max() == 1.0
    assert corners[..., 1].min() == 0.5 and corners[..., 1].max() == 2.5
    # each value still written at its own sample
    assert sorted((t.get_position(), t.get_text()) for t in ax.texts)[0] == ((-1.0, 0.5), "4")
    plt.close(fig)
