"""Figures of spmsm.plots_beyond: labelled axes with units, the paper-grid
rectangle at 0.6-1.4 x 0.8-1.2, the optima marked on the Pareto plot, the
nominal and paper values on the Monte Carlo histograms."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from helpers import assert_all_book_style  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from spmsm.paper import inputs
from spmsm.studies import optimize, pareto
from spmsm.report import figures_beyond
from spmsm.paper import printed as reference
from spmsm.studies import robustness
from spmsm.studies import tables  # noqa: E402
from spmsm.model.parameters import PAPER  # noqa: E402
from spmsm.studies.stability_map import stability_map  # noqa: E402

UNIT = re.compile(r"\([^()]*\S[^()]*\)\s*$")  # label ends with "(unit)"


@pytest.fixture(scope="module")
def small_map():
    """A 6 x 5 map over the chapter's range: stable and unstable points."""
    return stability_map(PAPER, np.linspace(0.2, 4.0, 6), np.linspace(0.4, 3.0, 5))


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _plot_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def _colorbar_labels(fig):
    return [ax.get_xlabel() or ax.get_ylabel() for ax in fig.axes
            if ax.get_label() == "<colorbar>"]


def _assert_labelled(fig):
    axes = _plot_axes(fig)
    assert axes
    for ax in axes:
        assert UNIT.search(ax.get_xlabel()), f"x label without a unit: {ax.get_xlabel()!r}"
        if ax.get_ylabel():
            assert UNIT.search(ax.get_ylabel()), f"y label without a unit: {ax.get_ylabel()!r}"
    assert any(ax.get_ylabel() for ax in axes)
    for text in _colorbar_labels(fig):
        assert UNIT.search(text), f"colour bar without a unit: {text!r}"


def test_map_heatmaps_labels_boundary_and_paper_grid(small_map):
    assert 0 < small_map["stable"].sum() < len(small_map), "the test map needs both kinds"
    fig = figures_beyond.map_heatmaps(small_map)
    axes = _plot_axes(fig)
    assert len(axes) == len(figures_beyond.MAP_PANELS)
    _assert_labelled(fig)
    assert len(_colorbar_labels(fig)) == len(axes)
    for ax in axes:
        rects = [p for p in ax.patches if isinstance(p, Rectangle)
                 and p.get_label() == figures_beyond.PAPER_GRID_LABEL]
        assert len(rects) == 1
        (x0, y0), (x1, y1) = rects[0].get_bbox().get_points()
        assert (x0, x1) == pytest.approx((0.6, 1.4))
        assert (y0, y1) == pytest.approx((0.8, 1.2))
        assert ax.collections, "no heat map or contour drawn"
    legend = fig.legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    assert "stability boundary (simulation)" in texts
    assert figures_beyond.PAPER_GRID_LABEL in texts


def test_paper_grid_rectangle_spans_the_papers_scales():
    r = figures_beyond.paper_grid_rectangle()
    assert r.get_x() == pytest.approx(min(inputs.SWEEP_SPEED_SCALES)) == pytest.approx(0.6)
    assert r.get_x() + r.get_width() == pytest.approx(1.4)
    assert r.get_y() == pytest.approx(0.8)
    assert r.get_y() + r.get_height() == pytest.approx(1.2)


def test_phase_margin_levels_outside_the_map_are_skipped():
    grid = np.array([[40.0, 50.0], [np.nan, 60.0]])
    assert figures_beyond._levels_in(grid, (30.0, 45.0, 70.0)) == [45.0]


def test_pareto_figure_marks_the_optima_and_the_papers_point(small_map):
    feasible = small_map[[optimize.violation(r, PAPER.motor.iq_max) == 0.0
                          for _, r in small_map.iterrows()]]
    assert len(feasible) >= 2
    cols = list(pareto.PARETO_COLUMNS)
    # two "optima": any two rows with the needed columns
    optima = {"F optimum": feasible.iloc[0], "ITAE optimum": feasible.iloc[-1]}
    paper = tables.schemes_metrics(PAPER).loc["optimized"]
    fig = figures_beyond.pareto_figure(feasible, optima=optima, paper_point=paper)
    _assert_labelled(fig)
    ax = _plot_axes(fig)[0]
    labelled = {line.get_label(): line for line in ax.get_lines()}
    for name, row in optima.items():
        assert name in labelled, f"{name} not marked"
        x, y = labelled[name].get_data()
        assert (x[0], y[0]) == pytest.approx((row[cols[0]], row[cols[1]]))
        assert name in [t.get_text() for t in ax.texts], f"{name} not annotated"
    ring = [line for line in ax.get_lines() if line.get_label().startswith("paper's choice")]
    assert len(ring) == 1
    assert ring[0].get_data()[0][0] == pytest.approx(paper["load_drop_rpm"])
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"F optimum", "ITAE optimum"} <= set(legend)
    # the marked points are inside the axes' limits
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for row in [*optima.values(), paper]:
        assert x0 < row[cols[0]] < x1 and y0 < row[cols[1]] < y1


def test_montecarlo_histograms_mark_nominal_and_paper():
    mc = robustness.montecarlo(PAPER, samples=12, seed=3)
    nominal = tables.table5(PAPER)
    fig = figures_beyond.montecarlo_histograms(mc.frame, nominal=nominal)
    axes = _plot_axes(fig)
    assert len(axes) == 2 * 3
    _assert_labelled(fig)
    for ax in axes:
        assert ax.get_ylabel() == "plants (count)"
        assert len(ax.patches) > 0, "no histogram bars"
        assert len(ax.lines) == 2, "nominal and paper lines expected"
    # first row: load drop, first column: manual
    xs = sorted(float(line.get_xdata()[0]) for line in axes[0].lines)
    assert xs == pytest.approx(sorted([nominal.loc["manual", "load_drop_rpm"],
                                       reference.TABLE5.loc["manual", "load_drop_rpm"]]))


def test_display_frame_rounds_and_keeps_types():
    df = pd.DataFrame({"a": [123.456789, 0.000123456789, True, 7, "ok"]})
    out = figures_beyond.display_frame(df, digits=4)
    assert out["a"].dtype == object
    assert out["a"].tolist() == [123.5, 0.0001235, True, 7, "ok"]
    assert figures_beyond.label("iq_peak_A").endswith("(A)")
    assert figures_beyond.label("Kpi") == "Kpi (V/A)"   # falls back to spmsm.report.figures


def test_beyond_figures_have_the_book_style(small_map):
    """At the text-column width of the book, no text below MIN_FONT_PT."""
    from matplotlib.text import Text

    from spmsm.report import figures

    with matplotlib.rc_context(figures.BOOK_STYLE):
        feasible = small_map[[optimize.violation(r, PAPER.motor.iq_max) == 0.0
                              for _, r in small_map.iterrows()]]
        mc = robustness.montecarlo(PAPER, samples=12, seed=3)
        figs = [figures_beyond.map_heatmaps(small_map),
                figures_beyond.pareto_figure(feasible, optima={"F optimum": feasible.iloc[0]}),
                figures_beyond.montecarlo_histograms(mc.frame, nominal=tables.table5(PAPER))]
        assert_all_book_style(figs)
