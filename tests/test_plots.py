"""Figures and tables of spmsm.plots: labelled axes with units, the zoom
window around the load step, the marked best point of the sweep heat map."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from spmsm.paper import inputs
from spmsm.report import figures as plots
from spmsm.paper import printed as reference
from spmsm.studies import tables as studies
from spmsm.control import tuning  # noqa: E402
from spmsm.studies import schemes  # noqa: E402
from spmsm.model.parameters import PAPER  # noqa: E402
from spmsm.sim.run import simulate  # noqa: E402

UNIT = re.compile(r"\([^()]*\S[^()]*\)\s*$")  # label ends with "(unit)"


@pytest.fixture(scope="module")
def runs():
    return {n: simulate(PAPER, schemes.scheme(n, PAPER)) for n in schemes.SCHEMES}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _assert_axes_labelled(fig):
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert axes
    for ax in axes:
        for text in (ax.get_xlabel(), ax.get_ylabel()):
            assert UNIT.search(text), f"axis label without a unit: {text!r}"


def test_time_figures_have_units_and_legend(runs):
    figs = [plots.speed_figure(runs, reference.TABLE5["load_drop_rpm"]),
            plots.torque_figure(runs), plots.currents_figure(runs["matched"])]
    for fig in figs:
        _assert_axes_labelled(fig)
        assert any(ax.get_legend() is not None for ax in fig.axes)


def test_zoom_window_contains_load_step(runs):
    t0, t1 = plots.zoom_window(runs)
    s = PAPER.scenario
    assert t0 < s.t_load_on < t1 <= s.t_load_off
    # the slowest recovery of the three schemes ends inside the window
    slowest = max(r.metrics["recovery_time_s"] for r in runs.values())
    assert s.t_load_on + slowest < t1
    fig = plots.speed_figure(runs, window=(t0, t1))
    zoom = fig.axes[1]
    assert zoom.get_xlim() == pytest.approx((t0, t1))
    # the zoomed curves contain each scheme's minimum speed (the load drop)
    drawn_min = min(np.min(l.get_ydata()) for l in zoom.get_lines()
                    if len(l.get_xdata()) > 2)
    assert drawn_min == pytest.approx(PAPER.scenario.n_ref
                                      - runs["manual"].metrics["load_drop_rpm"], abs=1e-9)


def test_paper_drop_lines_on_zoom(runs):
    fig = plots.speed_figure(runs, reference.TABLE5["load_drop_rpm"])
    zoom = fig.axes[1]
    levels = sorted(l.get_ydata()[0] for l in zoom.get_lines()
                    if len(l.get_xdata()) == 2 and l.get_xdata()[0] == 0
                    and np.ptp(l.get_ydata()) == 0)
    expected = sorted(PAPER.scenario.n_ref - reference.TABLE5["load_drop_rpm"])
    assert levels == pytest.approx(expected)


def test_heatmap_marks_the_sweep_minimum():
    sw = studies.sweep(PAPER)
    best = studies.sweep_best(sw)
    fig = plots.sweep_heatmap(sw, best=best, paper_best=reference.SWEEP_BEST)
    _assert_axes_labelled(fig)  # scales are relative: "(x matched ...)"
    ax = fig.axes[0]
    marks = [l for l in ax.get_lines() if l.get_label() == "lowest F (reproduced)"]
    assert len(marks) == 1
    x, y = marks[0].get_xdata()[0], marks[0].get_ydata()[0]
    ok = sw[sw["status"].isin(["ok", "limited"])]
    at = ok[np.isclose(ok["speed_scale"], x) & np.isclose(ok["current_scale"], y)]
    assert len(at) == 1 and at["F"].iloc[0] == ok["F"].min()
    assert "scale" in ax.get_xlabel() and "scale" in ax.get_ylabel()


def test_side_by_side_deviation():
    ours = reference.TABLE5 * 1.1
    df = plots.side_by_side(ours, reference.TABLE5, rounded=False)
    dev = df.xs("deviation (%)", axis=1, level=1)
    assert np.allclose(dev.to_numpy(), 10.0)
    assert df.shape == (3, 3 * len(reference.TABLE5.columns))


def test_save_table_writes_csv_and_link(tmp_path):
    df = pd.DataFrame({"a (s)": [0.1234567891]}, index=["x"])
    link = plots.save_table(df, "t.csv", folder=tmp_path / "tables")
    assert (tmp_path / "tables" / "t.csv").read_text().splitlines()[1] == "x,0.123457"
    assert "[t.csv](" in link and link.endswith("t.csv)")


def test_reading_changes_zero_for_identical_reading():
    readings = studies.readings(PAPER)
    changes = plots.reading_changes(readings)
    assert "default" not in changes.index.get_level_values("detail")
    # d_priority and vector limiting coincide when the voltage limit is not reached
    vl = changes.xs(("voltage_limit", "d_priority"), level=("detail", "value"))
    assert vl["overshoot_pct"].abs().max() < 0.01
