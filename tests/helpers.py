"""Shared fixtures-by-function for the core tests (kept out of conftest.py,
which the book's tests own)."""

from __future__ import annotations

import functools

import numpy as np

from spmsm.studies import tables
from spmsm.model.parameters import PAPER
from spmsm.report import figures


@functools.lru_cache(maxsize=None)
def table5():
    return tables.table5(PAPER)


@functools.lru_cache(maxsize=None)
def table6():
    return tables.table6(PAPER)


@functools.lru_cache(maxsize=None)
def paper_sweep():
    return tables.sweep(PAPER)


# -- the book's one figure style ----------------------------------------------------
def assert_book_style(fig):
    """Drawn at the text-column width, no text smaller than MIN_FONT_PT."""
    from matplotlib.text import Text

    width, _ = fig.get_size_inches()
    assert width <= figures.FIGURE_WIDTH_IN + 1e-9, f"figure {width:.2f} in wide"
    assert fig.dpi == figures.FIGURE_DPI
    fig.canvas.draw()                      # tick labels exist once drawn
    small = sorted({(t.get_fontsize(), t.get_text()[:30]) for t in fig.findobj(Text)
                    if t.get_visible() and t.get_text().strip()
                    and t.get_fontsize() < figures.MIN_FONT_PT - 1e-9})
    assert not small, f"text below {figures.MIN_FONT_PT} pt: {small[:5]}"
    # nothing sticks out of the figure (the book's PNG is cut to what is drawn)
    drawn = fig.get_tightbbox(fig.canvas.get_renderer()).width
    assert drawn <= figures.FIGURE_WIDTH_IN * 1.03, f"drawn {drawn:.2f} in wide"
    covered = _points_under_legends(fig)
    assert not covered, f"legends cover data points: {covered[:5]}"


def _points_under_legends(fig) -> list[tuple[str, int]]:
    """(curve label, number of its data points) for every curve of more than
    two points, scatter, or bar series (the bars' top centres) whose points a
    legend box covers, the legend drawn
    in its axes or in the figure: a reader cannot see data under a legend."""
    renderer = fig.canvas.get_renderer()
    legends = [(leg, [ax]) for ax in fig.axes if (leg := ax.get_legend()) is not None]
    legends += [(leg, fig.axes) for leg in fig.legends]
    covered = []
    for leg, axes in legends:
        box = leg.get_window_extent(renderer)
        for ax in axes:
            clip = ax.get_window_extent(renderer)
            data = [(l.get_label(), l.get_transform().transform(l.get_xydata()))
                    for l in ax.get_lines() if l.get_visible() and len(l.get_xdata()) > 2]
            data += [(c.get_label(), c.get_offset_transform().transform(c.get_offsets()))
                     for c in ax.collections
                     if c.get_visible() and len(c.get_offsets()) > 2]
            # bars (histograms, bar charts): the top centre of each bar
            from matplotlib.container import BarContainer
            for cont in ax.containers:
                if isinstance(cont, BarContainer) and len(cont.patches) > 2:
                    tops = [(r.get_x() + r.get_width() / 2, r.get_y() + r.get_height())
                            for r in cont.patches if r.get_visible() and r.get_height() != 0]
                    if tops:
                        data.append((cont.get_label(), ax.transData.transform(np.array(tops))))
            for name, xy in data:
                xy = np.asarray(xy, float)
                xy = xy[np.isfinite(xy).all(axis=1)]
                inside_axes = ((xy[:, 0] >= clip.x0) & (xy[:, 0] <= clip.x1)
                               & (xy[:, 1] >= clip.y0) & (xy[:, 1] <= clip.y1))
                under = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1)
                         & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1) & inside_axes)
                if under.any():
                    covered.append((name, int(under.sum())))
    return covered


def assert_all_book_style(figs) -> None:
    """:func:`assert_book_style` on each figure, every failure reported together
    (figure number, suptitle or first axes title, message)."""
    problems = []
    for k, fig in enumerate(figs):
        try:
            assert_book_style(fig)
        except AssertionError as err:
            title = fig._suptitle.get_text() if fig._suptitle else (
                fig.axes[0].get_title() if fig.axes else "")
            problems.append(f"figure {k} ({title}): {str(err).splitlines()[0]}")
    assert not problems, "\n".join(problems)
